<!--
  allegro_hand: in-hand cube turning with a Wonik Allegro hand (right hand, V4 kinematics) on a two-joint
  wrist (Jacta paper, Appendix C "Evaluation systems", "Allegro hand"). The hand lies palm up with the
  fingers along world +x; a 6 cm cube rests on the palm (free joint). Task: turn the cube by pi about the
  upright world z-axis while keeping it on the palm. Dimensions from Table tab:timings (observation
  98 = 2 x (nq + nv) with nq 25, nv 24; action 18); task weights from Table tab:task_parameters (task.yaml).

  Built from MuJoCo primitives only (no meshes); written for this project, no file copied.
  Where the numbers come from:
  - Kinematics (body offsets and orientations, joint axes, joint limits) and collision-box sizes: the
    Allegro Hand URDF (simlabrobotics/allegro_hand_ros, allegro_hand_description_right.urdf) and its
    MJCF conversion in MuJoCo Menagerie (google-deepmind/mujoco_menagerie, wonik_allegro/right_hand.xml).
    Links per finger: base (yaw) 16.4 mm, proximal 54 mm, medial 38.4 mm, distal 26.7 mm to the centre of
    a 12 mm-radius fingertip sphere; thumb: 17.7 / 51.4 / 42.3 mm. Finger bases 43.5 mm apart, the
    index and ring bases tilted by -/+5 degrees.
  - Masses: the inertial blocks of felixduvallet/allegro-hand-ros (allegro_hand_description_right.urdf):
    palm 0.4154 kg; base 0.0119, proximal 0.065, medial 0.0355, distal 0.0096, tip 0.0168 kg; thumb links
    0.0176 / 0.0119 / 0.038 / 0.0388, tip 0.0168 kg (0.955 kg in all). Inertias follow from the
    primitive shapes (the URDF's inertia tensors are not all positive definite).
  - Finger actuators: PD gains of Isaac Lab's Allegro configuration (isaac-sim/IsaacLab,
    isaaclab_assets/robots/allegro.py): stiffness kp = 3 N m/rad, damping kv = 0.1 N m s/rad, effort
    limit 0.5 N m (forcerange). Joint damping 0.1 N m s/rad as in Menagerie (revision dccf05b).
  - Wrist: the Allegro hand has no wrist; the two actuated wrist hinges (pitch about world y, roll about
    world x, +/-0.15 rad, kp 5, forcerange +/-5 N m, damping 0.5) follow the Jacta reference scene
    (bdaiinstitute/jacta-manipulation, models/xml/allegro_components/params_and_default.xml), as do the
    cube (6 cm, 0.15 kg), the 4 ms timestep, the pi-about-z goal and the floor 2 m below the palm.
  - Modelling choices (no public source): joint armature 1e-4 kg m^2 (reflected rotor inertia; keeps the
    light fingertips stable at 4 ms), gravcomp on the hand bodies (the Allegro controller compensates
    gravity), friction 0.8, hand-hand contacts off (only hand-cube and cube-floor collide), capsules for
    the phalanges.

  Joint numbering follows the Allegro's: <finger>_0 is the finger's yaw (abduction, axis z), _1.._3 flex
  about y (positive = towards the palm). thumb_0 rotates the thumb into opposition (axis -x), thumb_1
  abducts (axis z), thumb_2 and thumb_3 flex. Contact groups: hand contype 2, cube contype 1 /
  conaffinity 6, floor contype 4.
-->
<mujoco model="allegro_hand">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.004" integrator="implicitfast"/>

  <default>
    <geom condim="3" friction="0.8 0.005 0.0001"/>
    <default class="hand">
      <joint type="hinge" axis="0 1 0" damping="0.1" armature="0.0001"/>
      <position kp="3" kv="0.1" forcerange="-0.5 0.5"/>
      <geom contype="2" conaffinity="0" rgba="0.2 0.2 0.2 1"/>
      <site size="0.004" rgba="1 0.2 0.2 1"/>
      <default class="link">
        <geom type="capsule" size="0.0098"/>
      </default>
      <default class="tip">
        <geom type="sphere" size="0.012" mass="0.0168" rgba="0.9 0.9 0.9 1"/>
      </default>
      <default class="yaw">
        <joint axis="0 0 1" range="-0.47 0.47"/>
        <position ctrlrange="-0.47 0.47"/>
        <geom type="box" size="0.0098 0.01375 0.0082" pos="0 0 0.0082" mass="0.0119"/>
      </default>
      <default class="proximal">
        <joint range="-0.196 1.61"/>
        <position ctrlrange="-0.196 1.61"/>
      </default>
      <default class="medial">
        <joint range="-0.174 1.709"/>
        <position ctrlrange="-0.174 1.709"/>
      </default>
      <default class="distal">
        <joint range="-0.227 1.618"/>
        <position ctrlrange="-0.227 1.618"/>
      </default>
      <default class="thumb_rotation">
        <joint axis="-1 0 0" range="0.263 1.396"/>
        <position ctrlrange="0.263 1.396"/>
      </default>
      <default class="thumb_abduction">
        <joint axis="0 0 1" range="-0.105 1.163"/>
        <position ctrlrange="-0.105 1.163"/>
      </default>
      <default class="thumb_medial">
        <joint range="-0.189 1.644"/>
        <position ctrlrange="-0.189 1.644"/>
      </default>
      <default class="thumb_distal">
        <joint range="-0.162 1.719"/>
        <position ctrlrange="-0.162 1.719"/>
      </default>
      <default class="wrist">
        <joint damping="0.5" range="-0.15 0.15"/>
        <position kp="5" kv="0.3" forcerange="-5 5" ctrlrange="-0.15 0.15"/>
      </default>
    </default>
  </default>

  <worldbody>
    <light pos="0 -0.6 0.8" dir="0 1 -1.2"/>
    <!-- The floor lies 2 m below the palm, as in the reference scene. It used to be a table 0.15 m below:
         a cube pushed off the palm came to rest there upside down, and under Table 4's weights (turns about
         the cube's x and y weigh 1, about z 10) that state is 0.619 of the way to the goal (d 3.8 against
         9.9 at the start), where every tree stopped. From 2 m down a dropped cube is farther than the start. -->
    <geom name="floor" type="plane" pos="0 0 -2" size="3 3 0.05" contype="4" conaffinity="0"
          rgba="0.8 0.8 0.8 1"/>

    <!-- Palm frame = the URDF's base_link: x out of the palm (world z), z along the fingers (world x). -->
    <body name="palm" quat="0 1 0 1" childclass="hand" gravcomp="1">
      <joint name="wrist_pitch" class="wrist" axis="0 -1 0"/>
      <joint name="wrist_roll" class="wrist" axis="0 0 1"/>
      <geom name="palm" type="box" size="0.0204 0.0565 0.0475" pos="-0.0093 0 -0.0475" mass="0.4154"/>

      <body name="index_base" pos="0 0.0435 -0.001542" quat="0.999048 -0.0436194 0 0" gravcomp="1">
        <joint name="index_0" class="yaw"/>
        <geom name="index_base" class="yaw"/>
        <body name="index_proximal" pos="0 0 0.0164" gravcomp="1">
          <joint name="index_1" class="proximal"/>
          <geom name="index_proximal" class="link" fromto="0 0 0 0 0 0.054" mass="0.065"/>
          <body name="index_medial" pos="0 0 0.054" gravcomp="1">
            <joint name="index_2" class="medial"/>
            <geom name="index_medial" class="link" fromto="0 0 0 0 0 0.0384" mass="0.0355"/>
            <body name="index_distal" pos="0 0 0.0384" gravcomp="1">
              <joint name="index_3" class="distal"/>
              <geom name="index_distal" class="link" fromto="0 0 0 0 0 0.0147" mass="0.0096"/>
              <geom name="index_tip" class="tip" pos="0 0 0.0267"/>
              <site name="index_tip" pos="0 0 0.0267"/>
            </body>
          </body>
        </body>
      </body>

      <body name="middle_base" pos="0 0 0.0007" gravcomp="1">
        <joint name="middle_0" class="yaw"/>
        <geom name="middle_base" class="yaw"/>
        <body name="middle_proximal" pos="0 0 0.0164" gravcomp="1">
          <joint name="middle_1" class="proximal"/>
          <geom name="middle_proximal" class="link" fromto="0 0 0 0 0 0.054" mass="0.065"/>
          <body name="middle_medial" pos="0 0 0.054" gravcomp="1">
            <joint name="middle_2" class="medial"/>
            <geom name="middle_medial" class="link" fromto="0 0 0 0 0 0.0384" mass="0.0355"/>
            <body name="middle_distal" pos="0 0 0.0384" gravcomp="1">
              <joint name="middle_3" class="distal"/>
              <geom name="middle_distal" class="link" fromto="0 0 0 0 0 0.0147" mass="0.0096"/>
              <geom name="middle_tip" class="tip" pos="0 0 0.0267"/>
              <site name="middle_tip" pos="0 0 0.0267"/>
            </body>
          </body>
        </body>
      </body>

      <body name="ring_base" pos="0 -0.0435 -0.001542" quat="0.999048 0.0436194 0 0" gravcomp="1">
        <joint name="ring_0" class="yaw"/>
        <geom name="ring_base" class="yaw"/>
        <body name="ring_proximal" pos="0 0 0.0164" gravcomp="1">
          <joint name="ring_1" class="proximal"/>
          <geom name="ring_proximal" class="link" fromto="0 0 0 0 0 0.054" mass="0.065"/>
          <body name="ring_medial" pos="0 0 0.054" gravcomp="1">
            <joint name="ring_2" class="medial"/>
            <geom name="ring_medial" class="link" fromto="0 0 0 0 0 0.0384" mass="0.0355"/>
            <body name="ring_distal" pos="0 0 0.0384" gravcomp="1">
              <joint name="ring_3" class="distal"/>
              <geom name="ring_distal" class="link" fromto="0 0 0 0 0 0.0147" mass="0.0096"/>
              <geom name="ring_tip" class="tip" pos="0 0 0.0267"/>
              <site name="ring_tip" pos="0 0 0.0267"/>
            </body>
          </body>
        </body>
      </body>

      <body name="thumb_base" pos="-0.0182 0.019333 -0.045987" quat="0.477714 -0.521334 -0.521334 -0.477714"
            gravcomp="1">
        <joint name="thumb_0" class="thumb_rotation"/>
        <geom name="thumb_base" type="box" size="0.0179 0.017 0.02275" pos="-0.0179 0.009 0.0145" mass="0.0176"/>
        <body name="thumb_proximal" pos="-0.027 0.005 0.0399" gravcomp="1">
          <joint name="thumb_1" class="thumb_abduction"/>
          <geom name="thumb_proximal" class="link" fromto="0 0 0 0 0 0.0177" mass="0.0119"/>
          <body name="thumb_medial" pos="0 0 0.0177" gravcomp="1">
            <joint name="thumb_2" class="thumb_medial"/>
            <geom name="thumb_medial" class="link" fromto="0 0 0 0 0 0.0514" mass="0.038"/>
            <body name="thumb_distal" pos="0 0 0.0514" gravcomp="1">
              <joint name="thumb_3" class="thumb_distal"/>
              <geom name="thumb_distal" class="link" fromto="0 0 0 0 0 0.0303" mass="0.0388"/>
              <geom name="thumb_tip" class="tip" pos="0 0 0.0423"/>
              <site name="thumb_tip" pos="0 0 0.0423"/>
            </body>
          </body>
        </body>
      </body>
    </body>

    <body name="cube" pos="-0.015 0 0.0411">
      <freejoint name="cube"/>
      <geom name="cube" type="box" size="0.03 0.03 0.03" mass="0.15" contype="1" conaffinity="6"
            rgba="0.97 0.85 0.38 1"/>
      <site name="cube_center" size="0.004"/>
    </body>
  </worldbody>

  <actuator>
    <position name="wrist_pitch" joint="wrist_pitch" class="wrist"/>
    <position name="wrist_roll" joint="wrist_roll" class="wrist"/>
    <position name="index_0" joint="index_0" class="yaw"/>
    <position name="index_1" joint="index_1" class="proximal"/>
    <position name="index_2" joint="index_2" class="medial"/>
    <position name="index_3" joint="index_3" class="distal"/>
    <position name="middle_0" joint="middle_0" class="yaw"/>
    <position name="middle_1" joint="middle_1" class="proximal"/>
    <position name="middle_2" joint="middle_2" class="medial"/>
    <position name="middle_3" joint="middle_3" class="distal"/>
    <position name="ring_0" joint="ring_0" class="yaw"/>
    <position name="ring_1" joint="ring_1" class="proximal"/>
    <position name="ring_2" joint="ring_2" class="medial"/>
    <position name="ring_3" joint="ring_3" class="distal"/>
    <position name="thumb_0" joint="thumb_0" class="thumb_rotation"/>
    <position name="thumb_1" joint="thumb_1" class="thumb_abduction"/>
    <position name="thumb_2" joint="thumb_2" class="thumb_medial"/>
    <position name="thumb_3" joint="thumb_3" class="thumb_distal"/>
  </actuator>
</mujoco>
