<!--
  planar_hand: the paper's planar hand (Jacta paper, Appendix C "Evaluation systems", "Planar hand"): a fixed
  hand with two two-link fingers in the x-z plane carries a box on top and must lift, shift and turn it.
  Figures and where they come from:
  - paper: the task; state 14 / action 4 (Table tab:timings); weights, horizon and p_a in task.yaml (Table
    tab:task_parameters).
  - public reference bdaiinstitute/jacta-manipulation, models/xml/planar_hand.xml (the paper is silent on
    these): physics step 0.01 s with MuJoCo's default Euler integrator, gravity 9.81 m/s^2; a static base of
    two 0.05 m spheres (1 kg) at x = +-0.1 m; per finger a knuckle hinge at x = +-0.1 m (about y), a proximal
    link (capsule radius 0.05 m, half-length 0.05 m, centred 0.15 m out, 0.5 kg, plus a 0.05 m sphere of
    0.5 kg at 0.3 m) and a distal link hinged at 0.3 m (capsule as above, centred 0.15 m out, 0.5 kg); joint
    damping 2 N m s/rad, ranges 1.57 rad (proximal) and 2.4 rad (distal), fingers straight out at 0;
    position actuators kp 25 (no kv) with ctrlrange equal to the joint ranges and forcerange +-1000; a box of
    half-size 0.10 x 0.075 x 0.15 m and 0.4 kg on slide x, slide z (range +-5 m) and an unlimited hinge
    about -y, without joint damping; default contact parameters (friction 1); proximity sites at the
    centres of the four link capsules, measured to the box centre.
  - chosen here (no physical effect): names (the finger at -x is "left"), the box's two decorative marker
    geoms left out, colours. Joint axes and signs, body and geom order and the orientation of every geom are
    the reference's, so that contacts that only touch (the knuckle spheres on the proximal links sit at
    distance 0 in every finger pose) resolve with the same rounding: with the same controls this model
    follows the reference's to 1e-6 over 200 actions (checked by hand against the reference file).
  Joint values: finger angles (rad; the left finger at -x curls up with positive angles, the right finger
  at +x with negative ones, as in the reference); box_x, box_z = world x, z of the box centre (m, ref 0),
  box_theta (rad, about -y).
  qpos order: box_x, box_z, box_theta, right_proximal, right_distal, left_proximal, left_distal.
-->
<mujoco model="planar_hand">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.01" gravity="0 0 -9.81" integrator="Euler"/>

  <default>
    <default class="link">
      <geom type="capsule" size="0.05 0.05" mass="0.5" rgba="0.1 0.1 0.1 1"/>
    </default>
    <default class="finger">
      <joint type="hinge" axis="0 1 0" damping="2"/>
      <position kp="25" forcerange="-1000 1000"/>
      <default class="left_proximal">
        <joint range="0 1.57"/>
        <position ctrlrange="0 1.57"/>
      </default>
      <default class="left_distal">
        <joint range="0 2.4"/>
        <position ctrlrange="0 2.4"/>
      </default>
      <default class="right_proximal">
        <joint range="-1.57 0"/>
        <position ctrlrange="-1.57 0"/>
      </default>
      <default class="right_distal">
        <joint range="-2.4 0"/>
        <position ctrlrange="-2.4 0"/>
      </default>
    </default>
  </default>

  <worldbody>
    <light pos="0 -1.5 1.5" dir="0 1 -1"/>

    <body name="box">
      <joint name="box_x" type="slide" axis="1 0 0" range="-5 5"/>
      <joint name="box_z" type="slide" axis="0 0 1" range="-5 5"/>
      <joint name="box_theta" type="hinge" axis="0 -1 0"/>
      <geom name="box_geom" type="box" size="0.10 0.075 0.15" mass="0.4" rgba="0.7 0.5 0.3 1"/>
      <site name="box_center" size="0.01"/>
    </body>

    <body name="base">
      <geom name="right_knuckle" type="sphere" pos="0.1 0 0" quat="0.5 0 0.5 0" size="0.05" mass="1" rgba="0.9 0.9 0.9 1"/>
      <geom name="left_knuckle" type="sphere" pos="-0.1 0 0" quat="0.5 0 0.5 0" size="0.05" mass="1" rgba="0.9 0.9 0.9 1"/>

      <body name="right_proximal" pos="0.1 0 0">
        <joint name="right_proximal" class="right_proximal"/>
        <geom name="right_proximal_geom" class="link" pos="0.15 0 0" quat="0.5 0 0.5 0"/>
        <geom name="right_middle_joint" type="sphere" pos="0.3 0 0" quat="0.5 0 0.5 0" size="0.05" mass="0.5" rgba="0.9 0.9 0.9 1"/>
        <site name="right_proximal_mid" pos="0.15 0 0" size="0.01"/>
        <body name="right_distal" pos="0.3 0 0">
          <joint name="right_distal" class="right_distal"/>
          <geom name="right_distal_geom" class="link" pos="0.15 0 0" quat="0.5 0 0.5 0"/>
          <site name="right_distal_mid" pos="0.15 0 0" size="0.01"/>
        </body>
      </body>

      <body name="left_proximal" pos="-0.1 0 0">
        <joint name="left_proximal" class="left_proximal"/>
        <geom name="left_proximal_geom" class="link" pos="-0.15 0 0" quat="0.5 0 0.5 0"/>
        <geom name="left_middle_joint" type="sphere" pos="-0.3 0 0" quat="0.5 0 0.5 0" size="0.05" mass="0.5" rgba="0.9 0.9 0.9 1"/>
        <site name="left_proximal_mid" pos="-0.15 0 0" size="0.01"/>
        <body name="left_distal" pos="-0.3 0 0">
          <joint name="left_distal" class="left_distal"/>
          <geom name="left_distal_geom" class="link" pos="-0.15 0 0" quat="0.5 0 0.5 0"/>
          <site name="left_distal_mid" pos="-0.15 0 0" size="0.01"/>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="right_proximal" joint="right_proximal" class="right_proximal"/>
    <position name="right_distal" joint="right_distal" class="right_distal"/>
    <position name="left_proximal" joint="left_proximal" class="left_proximal"/>
    <position name="left_distal" joint="left_distal" class="left_distal"/>
  </actuator>
</mujoco>
