<!--
  The paper's planar hand with its box (Jacta paper, Appendix C "Evaluation systems", "Planar hand"), shared
  by planar_hand_flip and planar_hand_throw. Geometry as in the Jacta reference model
  (bdaiinstitute/jacta-manipulation, dexterity/models/xml/scenes/legacy/planar_hand.xml): a fixed base with
  two knuckles 0.2 m apart and two two-link fingers (0.3 m links, 0.05 m radius, 0.5 kg each, hinges about
  y, range 90 deg and 137 deg, position gain 25, joint damping 2) that lie flat at zero and curl upwards; a
  0.2 m x 0.3 m box of 0.4 kg rests on the base. Added here: a palm between the knuckles so the box rests
  flat, gravity compensation of the fingers and actuator damping kv. A scene includes it
  (<include file="../shared/upward_hand.xml"/>) and adds light, floor and any fixtures.
  Finger angles: positive = curl up towards the box (left axis +y, right axis -y). Box joint values: world
  x, world z of the centre (m), angle (rad). Contact groups: hand geoms contype 2 / conaffinity 1, so they
  touch the box (1 / 1) and the floor and fixtures (1 / 2), never each other.
-->
<mujoco model="upward_hand">
  <compiler angle="radian"/>
  <option timestep="0.01" integrator="implicitfast"/>

  <default>
    <geom condim="3" friction="1 0.005 0.0001"/>
    <default class="hand">
      <geom contype="2" conaffinity="1" rgba="0.3 0.5 0.9 1"/>
      <default class="proximal">
        <joint type="hinge" damping="2" limited="true" range="0 1.57"/>
        <geom type="capsule" size="0.05" mass="0.5"/>
        <position kp="25" kv="0.5" ctrllimited="true" ctrlrange="0 1.57"/>
      </default>
      <default class="distal">
        <joint type="hinge" damping="2" limited="true" range="0 2.4"/>
        <geom type="capsule" size="0.05" mass="0.5"/>
        <position kp="25" kv="0.5" ctrllimited="true" ctrlrange="0 2.4"/>
      </default>
    </default>
  </default>

  <worldbody>
    <geom name="palm_geom" class="hand" type="box" size="0.1 0.05 0.05" rgba="0.4 0.4 0.5 1"/>
    <geom name="left_knuckle" class="hand" type="sphere" pos="-0.1 0 0" size="0.05" rgba="0.4 0.4 0.5 1"/>
    <geom name="right_knuckle" class="hand" type="sphere" pos="0.1 0 0" size="0.05" rgba="0.4 0.4 0.5 1"/>

    <body name="left_proximal" pos="-0.1 0 0" gravcomp="1">
      <joint name="left_proximal" class="proximal" axis="0 1 0"/>
      <geom name="left_proximal_geom" class="proximal" fromto="-0.05 0 0 -0.3 0 0"/>
      <site name="left_proximal_mid" pos="-0.15 0 0" size="0.01"/>
      <body name="left_distal" pos="-0.3 0 0" gravcomp="1">
        <joint name="left_distal" class="distal" axis="0 1 0"/>
        <geom name="left_distal_geom" class="distal" fromto="0 0 0 -0.25 0 0"/>
        <site name="left_distal_mid" pos="-0.15 0 0" size="0.01"/>
      </body>
    </body>

    <body name="right_proximal" pos="0.1 0 0" gravcomp="1">
      <joint name="right_proximal" class="proximal" axis="0 -1 0"/>
      <geom name="right_proximal_geom" class="proximal" fromto="0.05 0 0 0.3 0 0"/>
      <site name="right_proximal_mid" pos="0.15 0 0" size="0.01"/>
      <body name="right_distal" pos="0.3 0 0" gravcomp="1">
        <joint name="right_distal" class="distal" axis="0 -1 0"/>
        <geom name="right_distal_geom" class="distal" fromto="0 0 0 0.25 0 0"/>
        <site name="right_distal_mid" pos="0.15 0 0" size="0.01"/>
      </body>
    </body>

    <body name="box" pos="0 0 0.2">
      <joint name="box_x" type="slide" axis="1 0 0" ref="0" damping="0.01"/>
      <joint name="box_z" type="slide" axis="0 0 1" ref="0.2" damping="0.01"/>
      <joint name="box_theta" type="hinge" axis="0 1 0" ref="0" damping="0.001"/>
      <geom name="box_geom" type="box" size="0.1 0.075 0.15" mass="0.4" contype="1" conaffinity="1"
            rgba="0.8 0.4 0.2 1"/>
      <site name="box_center" pos="0 0 0" size="0.01"/>
    </body>
  </worldbody>

  <actuator>
    <position name="left_proximal" joint="left_proximal" class="proximal"/>
    <position name="left_distal" joint="left_distal" class="distal"/>
    <position name="right_proximal" joint="right_proximal" class="proximal"/>
    <position name="right_distal" joint="right_distal" class="distal"/>
  </actuator>
</mujoco>
