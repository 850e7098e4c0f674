<!--
  The palm-down planar hand of the reorientation baseline tasks (planar_hand_rotate_90,
  planar_hand_rotate_180; Appendix C.2.2), where the box lies on a floor below the hand: physics options,
  defaults, the fixed palm with two two-link fingers (capsules, hinges about y, so they move in the x-z
  plane) and their position actuators. (planar_hand_flip and planar_hand_throw use the paper's upward hand
  that carries the box, upward_hand.xml.)
  A scene includes it (<include file="../shared/palm_down_hand.xml"/>, paths relative to the scene
  file) and adds the floor, the box and any fixtures. Finger joints: positive angle = flex towards the
  box (left finger axis -y, right finger axis +y). Contact groups: hand geoms contype 2 / conaffinity 1,
  so they touch the box and the floor (contype 1 / conaffinity 2) but never each other.
-->
<mujoco model="palm_down_hand">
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
    <body name="palm" pos="0 0 0.3">
      <geom name="palm_geom" type="box" size="0.09 0.03 0.015" friction="1 0.005 0.0001"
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
  </worldbody>

  <actuator>
    <position name="left_proximal" joint="left_proximal" class="proximal"/>
    <position name="left_distal" joint="left_distal" class="distal"/>
    <position name="right_proximal" joint="right_proximal" class="proximal"/>
    <position name="right_distal" joint="right_distal" class="distal"/>
  </actuator>
</mujoco>
