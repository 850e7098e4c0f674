# box_push_2d: the paper's box push 2D (Jacta paper, Appendix C). qpos order: pusher_x, pusher_y, box_x,
# box_y (world x / y of the box centres, m). Sources, key by key:
#   paper Table tab:task_parameters ("Box push 2D"): horizon 100, p_a [6 2 2 1], Q_d,o,q = diag(1, 1),
#     Q_p = 0.001 I, q_m = 0.001, n_epochs 150; Appendix C text: object velocity weights 0.1, robot weights 0,
#     the pusher starts between the box and the goal; base action step 0.4 s.
#   public reference bdaiinstitute/jacta-manipulation (examples/learning/config/box_push_2d.yml): start
#     (box at (2, 0), pusher at (0, 0)), the goal box x [-2.5, -1.5], y [-0.5, 0.5] that its searches and
#     episodes draw the box goal from (nominal goal (-2, 0), the box's centre), and the relative action range
#     2 m/s, i.e. alpha_max = 2 x 0.4 s = 0.8 m per axis.
#     Its start box, that searches and episodes draw the start from: pusher x, y [-0.5, 0.5], box x
#     [1.5, 2.5], y [-0.5, 0.5] (bound_lower / bound_upper of its start).
#   Multi-step actions (action.multi_step: retarget): each base step re-aims at the current robot position
#     plus the action, the reference's action end mode RELATIVE_TO_CURRENT_STATE (examples/planner/config/base.yml).
model: scene.xml
robot_joints: [pusher_x, pusher_y]
object_joints: [box_x, box_y]
start:
  qpos: [0.0, 0.0, 2.0, 0.0]
  qvel: [0.0, 0.0, 0.0, 0.0]
start_distribution:   # start velocities: start.qvel
  seed: 0
  qpos_lower: [-0.5, -0.5, 1.5, -0.5]
  qpos_upper: [0.5, 0.5, 2.5, 0.5]
goal:
  qpos: [0.0, 0.0, -2.0, 0.0]   # pusher position is irrelevant (robot weight 0)
  qvel: [0.0, 0.0, 0.0, 0.0]
goal_distribution:
  seed: 0
  qpos_lower: [0.0, 0.0, -2.5, -0.5]
  qpos_upper: [0.0, 0.0, -1.5, 0.5]
state_bounds:   # sub-goal box (the reference's goal_sub_bound defaults to its goal box)
  qpos_lower: [0.0, 0.0, -2.5, -0.5]
  qpos_upper: [0.0, 0.0, -1.5, 0.5]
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
  magnitude: [0.8, 0.8]
  multi_step: retarget   # each base step re-aims at q_robot(now) + a, as the reference's end mode
horizon: 100
planner:
  action_distribution: [6.0, 2.0, 2.0, 1.0]
learning:
  epochs: 150
sanity:
  max_abs_qpos: 100.0
  max_abs_qvel: 1000.0
