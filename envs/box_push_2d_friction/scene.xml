<!--
  box_push_2d_friction (our earlier, harder variant of the paper's box push 2D (envs/box_push_2d): sphere pusher, kp 400 / kv 40, frictionloss 2 on the box, implicitfast; kept with its committed results).
  Originally: planar pushing task (Jacta paper, Appendix C "Evaluation systems", "Box push 2D").
  An actuated pusher (slides pusher_x, pusher_y; no rotation) must push an unactuated box
  (slides box_x, box_y; no rotation) to a goal. The pusher starts between the box and the goal, so it
  has to move around the box before pushing it. Both boxes float 1 cm above a visual-only floor;
  ground friction of the box is modelled by frictionloss + damping on box_x / box_y.
  Dimensions from Table tab:timings (state 8, observation 16, action 2); task weights from
  Table tab:task_parameters (see task.yaml). Joint values are world x/y positions (ref = body pos).
  The pusher's collision shape is a sphere of radius 0.1 m: a box face on a box face gives four
  coincident contacts whose float32 (MuJoCo Warp) solution drifts ~1e-4 m from float64 MuJoCo per
  push, while one sphere contact agrees to ~1e-6 m (tests/test_sim.py).
-->
<mujoco model="box_push_2d_friction">
  <compiler angle="radian"/>
  <option timestep="0.01" integrator="implicitfast"/>

  <default>
    <geom condim="3" friction="0.5 0.005 0.0001"/>
  </default>

  <worldbody>
    <light pos="0.75 -1 2" dir="0 0.5 -1"/>
    <geom name="floor" type="plane" size="3 2 0.1" pos="0.75 0 0" rgba="0.8 0.8 0.8 1"
          contype="0" conaffinity="0"/>

    <body name="pusher" pos="1.0 0 0.11">
      <joint name="pusher_x" type="slide" axis="1 0 0" ref="1.0" damping="1"
             limited="true" range="-0.5 2.5"/>
      <joint name="pusher_y" type="slide" axis="0 1 0" ref="0" damping="1"
             limited="true" range="-1 1"/>
      <geom name="pusher_geom" type="sphere" size="0.1" mass="1" rgba="0.2 0.4 0.8 1"/>
      <site name="pusher_center" pos="0 0 0" size="0.01"/>
    </body>

    <body name="box" pos="0.5 0 0.11">
      <joint name="box_x" type="slide" axis="1 0 0" ref="0.5" damping="1" frictionloss="2"/>
      <joint name="box_y" type="slide" axis="0 1 0" ref="0" damping="1" frictionloss="2"/>
      <geom name="box_geom" type="box" size="0.1 0.1 0.1" mass="1" rgba="0.8 0.4 0.2 1"/>
      <site name="box_center" pos="0 0 0" size="0.01"/>
    </body>

    <site name="goal" pos="1.5 0 0.11" size="0.02" rgba="0 1 0 0.5"/>
  </worldbody>

  <actuator>
    <position name="pusher_x" joint="pusher_x" kp="400" kv="40" ctrlrange="-0.5 2.5" ctrllimited="true"/>
    <position name="pusher_y" joint="pusher_y" kp="400" kv="40" ctrlrange="-1 1" ctrllimited="true"/>
  </actuator>
</mujoco>
