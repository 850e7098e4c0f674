<!--
  planar_hand: planar in-hand manipulation (Jacta paper, Appendix C "Evaluation systems", "Planar hand").
  A fixed wrist (palm) above the floor carries two two-link fingers (capsules, hinge joints about y, so
  they move in the x-z plane); the hand is in hand.xml, shared with the baseline variants. The
  unactuated box on the floor has slide x, slide z and hinge y joints (x, z, theta). Task: lift the box
  (~0.1 m) and rotate it (0.6 rad).
  Dimensions from Table tab:timings (state 14, observation 28, action 4); task weights from
  Table tab:task_parameters (see task.yaml). Finger joints: positive angle = flex towards the box
  (left finger axis -y, right finger axis +y). Box joint values: world x, world z of the box centre, angle.
  Contacts: fingers/palm touch box and floor, never each other; box touches floor.
-->
<mujoco model="planar_hand">
  <include file="hand.xml"/>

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
