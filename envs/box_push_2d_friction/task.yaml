# box_push_2d_friction: our earlier, harder variant of the paper's box push 2D (envs/box_push_2d): sphere pusher, kp 400 / kv 40, frictionloss 2 on the box, implicitfast; kept with its committed results.
# Originally: Jacta paper, Appendix C, Table tab:task_parameters (row "Box push 2D").
# qpos order: pusher_x, pusher_y, box_x, box_y. The pusher starts between box and goal.
model: scene.xml
robot_joints: [pusher_x, pusher_y]
object_joints: [box_x, box_y]
start:
  qpos: [1.0, 0.0, 0.5, 0.0]
  qvel: [0.0, 0.0, 0.0, 0.0]
goal:
  qpos: [0.0, 0.0, 1.5, 0.0]   # pusher position is irrelevant (robot weight 0)
  qvel: [0.0, 0.0, 0.0, 0.0]
state_bounds:
  qpos_lower: [-0.5, -1.0, -0.3, -0.8]
  qpos_upper: [2.3, 1.0, 2.3, 0.8]
  qvel_lower: [0.0, 0.0, 0.0, 0.0]
  qvel_upper: [0.0, 0.0, 0.0, 0.0]
distance_weights:
  robot_position: [0.0, 0.0]
  robot_velocity: [0.0, 0.0]
  object_position: [1.0, 1.0]
  object_velocity: [0.1, 0.1]
proximity:
  sensors:
    - {robot_site: pusher_center, object_site: box_center}
  weight: 0.001
reachability_weight: 0.001
action:
  time_step: 0.4
  control_substeps: 1
  magnitude: [0.3, 0.3]
horizon: 100
planner:
  action_distribution: [6.0, 2.0, 2.0, 1.0]
learning:
  epochs: 150
sanity:
  max_abs_qpos: 100.0
  max_abs_qvel: 1000.0
