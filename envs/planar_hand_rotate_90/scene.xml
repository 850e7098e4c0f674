<!--
  planar_hand_rotate_90: planar-hand baseline task of the Jacta paper (Appendix C.2.2, "Baseline
  comparison"): reorient the box by 90 degrees (pi/2). The 90 degree turn can be done by tipping the box over an edge.
  The scene: the palm-down planar hand of ../shared/palm_down_hand.xml (fixed palm at z = 0.3 m, two
  two-link fingers in the x-z plane), the floor and the 8 cm box (slide x, slide z, hinge y). The goal
  (task.yaml) is the box back on the floor at x = 0, turned by pi/2 about y.
  Box joint values: world x, world z of the box centre (m), angle (rad).
-->
<mujoco model="planar_hand_rotate_90">
  <include file="../shared/palm_down_hand.xml"/>

  <worldbody>
    <light pos="0 -1 1.5" dir="0 1 -1"/>
    <geom name="floor" type="plane" size="1 1 0.1" friction="0.5 0.005 0.0001" contype="1" conaffinity="2"
          rgba="0.8 0.8 0.8 1"/>

    <body name="box" pos="0 0 0.04">
      <joint name="box_x" type="slide" axis="1 0 0" ref="0" damping="0.01"/>
      <joint name="box_z" type="slide" axis="0 0 1" ref="0.04" damping="0.01"/>
      <joint name="box_theta" type="hinge" axis="0 1 0" ref="0" damping="0.001"/>
      <geom name="box_geom" type="box" size="0.04 0.04 0.04" mass="0.1" friction="0.5 0.005 0.0001"
            contype="1" conaffinity="1" rgba="0.8 0.4 0.2 1"/>
      <site name="box_left" pos="-0.04 0 0" size="0.005"/>
      <site name="box_right" pos="0.04 0 0" size="0.005"/>
      <site name="box_center" pos="0 0 0" size="0.005"/>
    </body>
  </worldbody>
</mujoco>
