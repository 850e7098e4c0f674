<!--
  box_push_2d: the paper's planar box push (Jacta paper, Appendix C "Evaluation systems", "Box push 2D"): an
  actuated pusher box (slides x, y; no rotation) starts between an unactuated box (slides x, y) and the goal,
  so it has to move around the box before it can push it there.
  Figures and where they come from:
  - paper: the task and its start layout; state 8 / action 2 (Table tab:timings); weights, horizon and p_a
    in task.yaml (Table tab:task_parameters).
  - public reference bdaiinstitute/jacta-manipulation, models/xml/box_push_2d.xml and
    examples/learning/config/box_push_2d.yml (the paper is silent on these): physics step 0.01 s with
    MuJoCo's default Euler integrator; two boxes of half-size 0.25 x 0.25 x 0.1 m, 1 kg each, frictionless
    against each other (the reference's friction 0; here condim 1, the same frictionless contact, because
    MuJoCo Warp warns that friction 0 under condim 3 may produce NaN), on slide joints x and y with joint
    damping 1 N s/m and no range; position actuators of gain kp 10 (no kv) with forcerange [-1000, 1000] N; the control range is the reference's action bounds
    [-3.5, 3.5] m in x and [-1.5, 1.5] m in y (inside its actuator ctrlrange [-10, 10]); the floor lies
    0.9 m below the boxes (no ground contact); the proximity sensor is the distance of the box centres.
  - chosen here (no physical effect): names, the visual-only floor, colours.
  Joint values are world x / y of the box centres (bodies at the origin, ref 0). qpos order: pusher_x,
  pusher_y, box_x, box_y.
-->
<mujoco model="box_push_2d">
  <compiler angle="radian"/>
  <option timestep="0.01" integrator="Euler"/>

  <worldbody>
    <light pos="0 -3 6" dir="0 0.5 -1"/>
    <geom name="floor" type="plane" pos="0 0 -0.9" size="5 3 0.1" rgba="0.2 0.3 0.5 1" contype="0" conaffinity="0"/>

    <body name="pusher">
      <joint name="pusher_x" type="slide" axis="1 0 0" damping="1"/>
      <joint name="pusher_y" type="slide" axis="0 1 0" damping="1"/>
      <geom name="pusher_geom" type="box" size="0.25 0.25 0.1" mass="1" condim="1" rgba="0.9 0.5 0.5 1"/>
      <site name="pusher_center" size="0.02"/>
    </body>

    <body name="box">
      <joint name="box_x" type="slide" axis="1 0 0" damping="1"/>
      <joint name="box_y" type="slide" axis="0 1 0" damping="1"/>
      <geom name="box_geom" type="box" size="0.25 0.25 0.1" mass="1" condim="1" rgba="0.1 0.5 0.5 1"/>
      <site name="box_center" size="0.02"/>
    </body>
  </worldbody>

  <actuator>
    <position name="pusher_x" joint="pusher_x" kp="10" ctrllimited="true" ctrlrange="-3.5 3.5"
              forcelimited="true" forcerange="-1000 1000"/>
    <position name="pusher_y" joint="pusher_y" kp="10" ctrllimited="true" ctrlrange="-1.5 1.5"
              forcelimited="true" forcerange="-1000 1000"/>
  </actuator>
</mujoco>
