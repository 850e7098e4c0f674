<!--
  box_push: the paper's 1-D box push (Jacta paper, Appendix C "Evaluation systems", "Box push"): an actuated
  pusher box (robot) pushes an unactuated box (object) along x to a goal; it can push, never pull.
  Figures and where they come from:
  - paper: the task itself; state 4 / action 1 (Table tab:timings); the weights, horizon and p_a are in
    task.yaml (Table tab:task_parameters).
  - public reference bdaiinstitute/jacta-manipulation, models/xml/box_push.xml (the paper is silent on
    these): physics step 0.01 s with MuJoCo's default Euler integrator; two boxes of half-size
    0.25 x 0.1 x 0.1 m and 1 kg each on slide joints along x with joint damping 1 N s/m and no range;
    a position actuator of gain kp 10 (no kv; the joint damping damps it) with ctrlrange [-10, 10] m and
    forcerange [-1000, 1000] N; the floor lies 0.9 m below the boxes, so nothing but the pusher touches
    the box (no ground friction); the proximity sensor is the distance between the two box centres.
  - chosen here (no physical effect): geom and site names, the visual-only floor, colours.
  Joint values are world x of the box centres (both bodies sit at x = 0 with ref 0). qpos order:
  pusher_x, box_x.
-->
<mujoco model="box_push">
  <compiler angle="radian"/>
  <option timestep="0.01" integrator="Euler"/>

  <worldbody>
    <light pos="5 -4 6" dir="0 0.5 -1"/>
    <geom name="floor" type="plane" pos="5 0 -0.9" size="8 2 0.1" rgba="0.2 0.3 0.5 1" contype="0" conaffinity="0"/>

    <body name="pusher">
      <joint name="pusher_x" type="slide" axis="1 0 0" damping="1"/>
      <geom name="pusher_geom" type="box" size="0.25 0.1 0.1" mass="1" rgba="0.9 0.5 0.5 1"/>
      <site name="pusher_center" size="0.02"/>
    </body>

    <body name="box">
      <joint name="box_x" type="slide" axis="1 0 0" damping="1"/>
      <geom name="box_geom" type="box" size="0.25 0.1 0.1" mass="1" rgba="0.1 0.5 0.5 1"/>
      <site name="box_center" size="0.02"/>
    </body>
  </worldbody>

  <actuator>
    <position name="pusher_x" joint="pusher_x" kp="10" ctrllimited="true" ctrlrange="-10 10"
              forcelimited="true" forcerange="-1000 1000"/>
  </actuator>
</mujoco>
