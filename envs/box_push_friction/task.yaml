# box_push_friction: our earlier, harder variant of the paper's box push (envs/box_push): a sphere pusher on a stiff PD servo (kp 400, kv 40) against a box with friction 0.5, frictionloss 2, implicitfast; kept with its committed results.
# Originally: Jacta paper, Appendix C, Table tab:task_parameters (row "Box push").
model: scene.xml
robot_joints: [pusher_x]
object_joints: [box_x]
start:
  qpos: [0.0, 0.5]
  qvel: [0.0, 0.0]
goal:
  qpos: [0.0, 1.5]   # pusher position is irrelevant (robot weight 0)
  qvel: [0.0, 0.0]
state_bounds:
  qpos_lower: [-0.5, 0.5]
  qpos_upper: [2.3, 2.5]
  qvel_lower: [0.0, 0.0]
  qvel_upper: [0.0, 0.0]
distance_weights:
  robot_position: [0.0]
  robot_velocity: [0.0]
  object_position: [1.0]
  object_velocity: [0.1]
proximity:
  sensors:
    - {robot_site: pusher_front, object_site: box_back}
  weight: 1.0
reachability_weight: 1.0
action:
  time_step: 0.4
  control_substeps: 1
  magnitude: [0.3]
horizon: 75
planner:
  action_distribution: [1.0, 1.0, 2.0, 2.0]
learning:
  epochs: 150
sanity:
  max_abs_qpos: 100.0
  max_abs_qvel: 1000.0
