<!--
  floating_hand_quarter_turn (our earlier variant of the paper's floating hand (envs/floating_hand): a palm-down hand with thin fingers picking an 8 cm box off the floor, fixed goal shift 0.2 m + lift 0.1 m + quarter turn; kept with its committed results).
  Originally: planar hand on a moving wrist (Jacta paper, Appendix C "Evaluation systems", "Floating hand").
  Same two two-link fingers as planar_hand (capsules, hinges about y, x-z plane), but the wrist (palm)
  moves in x and z with two actuated slide joints (wrist_x, wrist_z; gravcomp="1" on all hand bodies).
  The unactuated box on the floor has slide x, slide z and hinge y joints (x, z, theta).
  Task: reorient the box by pi/2 and move it in space (lift 0.1 m, shift +0.2 m in x).
  Dimensions from Table tab:timings (state 18, observation 36, action 6); task weights from
  Table tab:task_parameters (see task.yaml). Finger joints: positive angle = flex towards the box.
  Joint values: wrist_x / wrist_z = world position of the palm centre; box = world x, z of centre, angle.
  Contacts: fingers/palm touch box and floor, never each other; box touches floor.
-->
<mujoco model="floating_hand_quarter_turn">
  <compiler angle="radian"/>
  <option timestep="0.005" integrator="implicitfast"/>

  <default>
    <geom condim="3"/>
    <default class="finger">
      <joint type="hinge" damping="0.05" armature="0.002" limited="true"/>
      <geom type="capsule" size="0.012" friction="1 0.005 0.0001" contype="2" conaffinity="1"
            rgba="0.3 0.5 0.9 1"/>
    </default>
    <default class="proximal">
      <position kp="5" kv="0.3" ctrllimited="true" ctrlrange="-1.0 1.2"/>
    </default>
    <default class="distal">
      <position kp="3" kv="0.17" ctrllimited="true" ctrlrange="-0.3 2.2"/>
    </default>
  </default>

  <worldbody>
    <light pos="0 -1 1.5" dir="0 1 -1"/>
    <geom name="floor" type="plane" size="1.5 1 0.1" friction="0.5 0.005 0.0001" contype="1" conaffinity="2"
          rgba="0.8 0.8 0.8 1"/>

    <body name="palm" pos="0 0 0.3" gravcomp="1">
      <joint name="wrist_x" type="slide" axis="1 0 0" ref="0" damping="1" limited="true" range="-0.4 0.6"/>
      <joint name="wrist_z" type="slide" axis="0 0 1" ref="0.3" damping="1" limited="true" range="0.22 0.55"/>
      <geom name="palm_geom" type="box" size="0.09 0.03 0.015" mass="0.3" friction="1 0.005 0.0001"
            contype="2" conaffinity="1" rgba="0.4 0.4 0.5 1"/>

      <body name="left_proximal" pos="-0.07 0 -0.015" gravcomp="1">
        <joint name="left_proximal" class="finger" axis="0 -1 0" range="-1.0 1.2"/>
        <geom name="left_proximal_geom" class="finger" fromto="0 0 0 0 0 -0.12"/>
        <body name="left_distal" pos="0 0 -0.12" gravcomp="1">
          <joint name="left_distal" class="finger" axis="0 -1 0" range="-0.3 2.2"/>
          <geom name="left_distal_geom" class="finger" fromto="0 0 0 0 0 -0.12"/>
          <site name="left_tip" pos="0 0 -0.12" size="0.005"/>
        </body>
      </body>

      <body name="right_proximal" pos="0.07 0 -0.015" gravcomp="1">
        <joint name="right_proximal" class="finger" axis="0 1 0" range="-1.0 1.2"/>
        <geom name="right_proximal_geom" class="finger" fromto="0 0 0 0 0 -0.12"/>
        <body name="right_distal" pos="0 0 -0.12" gravcomp="1">
          <joint name="right_distal" class="finger" axis="0 1 0" range="-0.3 2.2"/>
          <geom name="right_distal_geom" class="finger" fromto="0 0 0 0 0 -0.12"/>
          <site name="right_tip" pos="0 0 -0.12" size="0.005"/>
        </body>
      </body>
    </body>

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

  <actuator>
    <position name="wrist_x" joint="wrist_x" kp="300" kv="25" ctrlrange="-0.4 0.6" ctrllimited="true"/>
    <position name="wrist_z" joint="wrist_z" kp="300" kv="25" ctrlrange="0.22 0.55" ctrllimited="true"/>
    <position name="left_proximal" joint="left_proximal" class="proximal"/>
    <position name="left_distal" joint="left_distal" class="distal"/>
    <position name="right_proximal" joint="right_proximal" class="proximal"/>
    <position name="right_distal" joint="right_distal" class="distal"/>
  </actuator>
</mujoco>
