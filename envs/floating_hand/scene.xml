<!--
  floating_hand: the paper's floating hand (Jacta paper, Appendix C "Evaluation systems", "Floating hand"):
  the planar hand's kinematics on a wrist that moves in x and z, above a box lying on the floor; the task is
  to reorient the box and move it in space.
  Figures and where they come from:
  - paper: the task; state 18 / action 6 (Table tab:timings); weights, horizon and p_a in task.yaml (Table
    tab:task_parameters).
  - public reference bdaiinstitute/jacta-manipulation, models/xml/floating_hand.xml and
    examples/learning/config/floating_hand.yml (the paper is silent on these): physics step 0.01 s with
    MuJoCo's default Euler integrator, gravity 9.81 m/s^2; a wrist body of two 0.05 m spheres (1 kg each) at
    x = +-0.1 m on slide joints x and z (damping 50 N s/m, range +-2 m, position actuators kp 35, forcerange
    +-1000 N), gravity-compensated like the fingers; the spheres' contacts win by priority 4 with friction
    0.5, solref (0.01, 1) and solimp (0.01, 0.95, 0.001, 0.5, 2); fingers as in the planar hand (knuckle
    hinges at x = +-0.1 m about y, proximal capsule radius 0.05 m, half-length 0.05 m, centred 0.15 m out,
    0.5 kg, plus a 0.5 kg sphere at 0.3 m; distal capsule centred 0.15 m beyond the 0.3 m hinge, 0.5 kg),
    joint damping 2, ranges 1.57 rad (proximal) and 2.4 rad (distal), position actuators kp 35 (no kv), fingers
    straight out at 0 and curling down; a box of half-size 0.10 x 0.075 x 0.15 m and 0.4 kg on slide x,
    slide z (range +-5 m) and an unlimited hinge about -y, without joint damping; a floor whose top is z = 0;
    default contact parameters elsewhere (friction 1). Control ranges are the reference's learning action
    bounds where they are narrower than its actuator ranges: wrist z [0.2, 2] m, distal joints [0, pi/2].
    Proximity sites at the centres of the four link capsules, measured to the box centre.
  - chosen here (no physical effect): names (the finger at -x is "left"), the wrist x axis (+x; the
    reference's is -x, its range and task symmetric about 0), hinge axes signed so that a positive angle
    curls a finger down, the box's two decorative marker geoms left out, colours.
  Joint values: wrist_x, wrist_z = world x, z of the wrist (m, ref 0); finger angles (rad); box_x, box_z =
  world x, z of the box centre (m, ref 0); box_theta (rad). qpos order: wrist_x, wrist_z, left_proximal,
  left_distal, right_proximal, right_distal, box_x, box_z, box_theta.
-->
<mujoco model="floating_hand">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.01" gravity="0 0 -9.81" integrator="Euler"/>

  <default>
    <default class="link">
      <geom type="capsule" size="0.05 0.05" mass="0.5" rgba="0.1 0.1 0.1 1"/>
    </default>
    <default class="wrist">
      <joint type="slide" damping="50" range="-2 2"/>
      <position kp="35" forcerange="-1000 1000"/>
    </default>
    <default class="finger">
      <joint type="hinge" damping="2"/>
      <position kp="35" forcerange="-1000 1000"/>
      <default class="proximal">
        <joint range="0 1.57"/>
        <position ctrlrange="0 1.57"/>
      </default>
      <default class="distal">
        <joint range="0 2.4"/>
        <position ctrlrange="0 1.5707963"/>
      </default>
    </default>
  </default>

  <worldbody>
    <light pos="0 -2 2" dir="0 1 -1"/>
    <geom name="floor" type="box" pos="0 0 -0.1" size="10 10 0.1" rgba="0.2 0.3 0.5 1"/>

    <body name="wrist" gravcomp="1">
      <joint name="wrist_x" class="wrist" axis="1 0 0"/>
      <joint name="wrist_z" class="wrist" axis="0 0 1"/>
      <geom name="left_knuckle" type="sphere" pos="-0.1 0 0" size="0.05" mass="1" priority="4" friction="0.5 0.005 0.0001"
            solref="0.01 1" solimp="0.01 0.95 0.001 0.5 2" rgba="0.9 0.9 0.9 1"/>
      <geom name="right_knuckle" type="sphere" pos="0.1 0 0" size="0.05" mass="1" priority="4" friction="0.5 0.005 0.0001"
            solref="0.01 1" solimp="0.01 0.95 0.001 0.5 2" rgba="0.9 0.9 0.9 1"/>

      <body name="left_proximal" pos="-0.1 0 0" gravcomp="1">
        <joint name="left_proximal" class="proximal" axis="0 -1 0"/>
        <geom name="left_proximal_geom" class="link" pos="-0.15 0 0" quat="0.5 0 0.5 0"/>
        <geom name="left_middle_joint" type="sphere" pos="-0.3 0 0" size="0.05" mass="0.5" rgba="0.9 0.9 0.9 1"/>
        <site name="left_proximal_mid" pos="-0.15 0 0" size="0.01"/>
        <body name="left_distal" pos="-0.3 0 0" gravcomp="1">
          <joint name="left_distal" class="distal" axis="0 -1 0"/>
          <geom name="left_distal_geom" class="link" pos="-0.15 0 0" quat="0.5 0 0.5 0"/>
          <site name="left_distal_mid" pos="-0.15 0 0" size="0.01"/>
        </body>
      </body>

      <body name="right_proximal" pos="0.1 0 0" gravcomp="1">
        <joint name="right_proximal" class="proximal" axis="0 1 0"/>
        <geom name="right_proximal_geom" class="link" pos="0.15 0 0" quat="0.5 0 0.5 0"/>
        <geom name="right_middle_joint" type="sphere" pos="0.3 0 0" size="0.05" mass="0.5" rgba="0.9 0.9 0.9 1"/>
        <site name="right_proximal_mid" pos="0.15 0 0" size="0.01"/>
        <body name="right_distal" pos="0.3 0 0" gravcomp="1">
          <joint name="right_distal" class="distal" axis="0 1 0"/>
          <geom name="right_distal_geom" class="link" pos="0.15 0 0" quat="0.5 0 0.5 0"/>
          <site name="right_distal_mid" pos="0.15 0 0" size="0.01"/>
        </body>
      </body>
    </body>

    <body name="box">
      <joint name="box_x" type="slide" axis="1 0 0" range="-5 5"/>
      <joint name="box_z" type="slide" axis="0 0 1" range="-5 5"/>
      <joint name="box_theta" type="hinge" axis="0 -1 0"/>
      <geom name="box_geom" type="box" size="0.10 0.075 0.15" mass="0.4" rgba="0.7 0.5 0.3 1"/>
      <site name="box_center" size="0.01"/>
    </body>
  </worldbody>

  <actuator>
    <position name="wrist_x" joint="wrist_x" class="wrist" ctrlrange="-2 2"/>
    <position name="wrist_z" joint="wrist_z" class="wrist" ctrlrange="0.2 2"/>
    <position name="left_proximal" joint="left_proximal" class="proximal"/>
    <position name="left_distal" joint="left_distal" class="distal"/>
    <position name="right_proximal" joint="right_proximal" class="proximal"/>
    <position name="right_distal" joint="right_distal" class="distal"/>
  </actuator>
</mujoco>
