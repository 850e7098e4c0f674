# box_push: the paper's box push (Jacta paper, Appendix C). qpos order: pusher_x, box_x (world x of the
# box centres, m). Sources, key by key:
#   paper Table tab:task_parameters ("Box push"): horizon 75, p_a [1 1 2 2], Q_d,o,q = diag(1), Q_p = I,
#     q_m = 1, n_epochs 150; Appendix C text: object velocity weight 0.1, robot weights 0; Table
#     tab:plannerparameters: base action step 0.4 s.
#   public reference bdaiinstitute/jacta-manipulation (examples/learning/config/box_push.yml and
#     examples/planner/config/task/box_push.yml, the same task): the start box (box 8.5 .. 9.5, pusher
#     -0.5 .. 0.5; its bound_lower [8.5, -0.5], bound_upper [9.5, 0.5] in (box, pusher) order) that its
#     searches and episodes draw the start from, around the nominal start (box at 9.0, pusher at 0); the goal
#     box [10.5, 11.5] that they draw the box goal from; and the relative action range 1 m/s, i.e.
#     alpha_max = 1 x 0.4 s = 0.4 m. The reference also names a goal "state" of 10.0, outside its own
#     sampling box; its searches never use it, so the nominal goal here is the box's centre, 11.0.
#   Multi-step actions (action.multi_step: retarget): each base step re-aims at the current robot position
#     plus the action, the reference's action end mode RELATIVE_TO_CURRENT_STATE (examples/planner/config/base.yml).
model: scene.xml
robot_joints: [pusher_x]
object_joints: [box_x]
start:
  qpos: [0.0, 9.0]
  qvel: [0.0, 0.0]
start_distribution:   # start velocities: start.qvel
  seed: 0
  qpos_lower: [-0.5, 8.5]
  qpos_upper: [0.5, 9.5]
goal:
  qpos: [0.0, 11.0]   # pusher position is irrelevant (robot weight 0)
  qvel: [0.0, 0.0]
goal_distribution:
  seed: 0
  qpos_lower: [0.0, 10.5]
  qpos_upper: [0.0, 11.5]
state_bounds:   # sub-goal box (the reference's goal_sub_bound defaults to its goal box)
  qpos_lower: [0.0, 10.5]
  qpos_upper: [0.0, 11.5]
  qvel_lower: [0.0, 0.0]
  qvel_upper: [0.0, 0.0]
distance_weights:
  robot_position: [0.0]
  robot_velocity: [0.0]
  object_position: [1.0]
  object_velocity: [0.1]
proximity:
  sensors:
    - {robot_site: pusher_center, object_site: box_center}
  weight: 1.0
reachability_weight: 1.0
action:
  time_step: 0.4
  control_substeps: 1
  magnitude: [0.4]
  multi_step: retarget   # each base step re-aims at q_robot(now) + a, as the reference's end mode
horizon: 75
planner:
  action_distribution: [1.0, 1.0, 2.0, 2.0]
learning:
  epochs: 150
sanity:
  max_abs_qpos: 100.0
  max_abs_qvel: 1000.0
