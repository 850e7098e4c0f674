<!--
  planar_hand_throw: planar-hand baseline task of the Jacta paper (Appendix C.2.2, "Baseline
  comparison"): throw the box onto a shelf. The scene: the palm-down planar hand (
  ../shared/palm_down_hand.xml: fixed palm at z = 0.3 m, two two-link fingers in the x-z plane; the floor;
  the 8 cm box with slide x, slide z, hinge y) plus a static shelf: a box 0.10 m high whose top spans
  x = 0.25 .. 0.55 m. The left fingertip reaches x = 0.16 m at most, so a box pinched between the
  fingertips has its centre at x < 0.21 m, short of the shelf edge, and there is no support in the gap:
  the box has to cross it in flight (a throw or a flick). Goal (task.yaml): the box resting flat on the
  shelf, centre at x = 0.33 m (4 cm in from the edge), z = 0.14 m, angle 0.
  Box joint values: world x, world z of the box centre (m), angle (rad).
-->
<mujoco model="planar_hand_throw">
  <include file="../shared/palm_down_hand.xml"/>

  <worldbody>
    <light pos="0 -1 1.5" dir="0 1 -1"/>
    <geom name="floor" type="plane" size="1 1 0.1" friction="0.5 0.005 0.0001" contype="1" conaffinity="2"
          rgba="0.8 0.8 0.8 1"/>
    <geom name="shelf" type="box" pos="0.40 0 0.05" size="0.15 0.1 0.05" friction="0.5 0.005 0.0001"
          contype="1" conaffinity="2" rgba="0.55 0.45 0.35 1"/>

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
