# floating_hand: the paper's floating hand (Jacta paper, Appendix C). qpos order: wrist_x, wrist_z (m),
# left_proximal, left_distal, right_proximal, right_distal (rad, positive = curl down), box_x, box_z (world
# x, z of the box centre, m), box_theta (rad, about -y). Sources, key by key:
#   paper Table tab:task_parameters ("Floating hand"): horizon 100, p_a [1 1 1 1], Q_d,o,q = diag(1, 2, pi/2),
#     Q_p = 0.01 I, q_m = 0.01, n_epochs 150; Appendix C text: object velocity weights 0.1, robot weights 0,
#     "reorient a box and move it in space"; base action step 0.4 s.
#   public reference bdaiinstitute/jacta-manipulation (examples/learning/config/floating_hand.yml): start
#     (box on the floor at x 0, z 0.15, theta 0; wrist at x 0, z 0.5; fingers straight), the goal box
#     x [-0.5, 0.5], z [0.15, 0.5], theta pi that its searches and episodes draw the goal from (nominal goal
#     x 0, z 0.5, theta pi; wrist there at z 1, irrelevant), and the relative action range (2, 2, 2, 4, 2, 4)
#     per second, i.e. alpha_max = 0.4 s x range.
#     Its start box, that searches and episodes draw the start from: box x and wrist x [-0.5, 0.5], wrist z
#     [0.5, 1.0], the rest nominal.
#   Multi-step actions (action.multi_step: retarget): each base step re-aims at the current robot position
#     plus the action, the reference's action end mode RELATIVE_TO_CURRENT_STATE (examples/planner/config/base.yml).
model: scene.xml
robot_joints: [wrist_x, wrist_z, left_proximal, left_distal, right_proximal, right_distal]
object_joints: [box_x, box_z, box_theta]
start:
  qpos: [0.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.15, 0.0]
  qvel: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
start_distribution:   # start velocities: start.qvel
  seed: 0
  qpos_lower: [-0.5, 0.5, 0.0, 0.0, 0.0, 0.0, -0.5, 0.15, 0.0]
  qpos_upper: [0.5, 1.0, 0.0, 0.0, 0.0, 0.0, 0.5, 0.15, 0.0]
goal:
  qpos: [0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.5, 3.14159265]   # hand pose irrelevant (robot weight 0)
  qvel: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
goal_distribution:
  seed: 0
  qpos_lower: [0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -0.5, 0.15, 3.14159265]
  qpos_upper: [0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.5, 0.5, 3.14159265]
state_bounds:   # sub-goal box (the reference's goal_sub_bound defaults to its goal box)
  qpos_lower: [0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -0.5, 0.15, 3.14159265]
  qpos_upper: [0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.5, 0.5, 3.14159265]
  qvel_lower: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  qvel_upper: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
distance_weights:
  robot_position: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  robot_velocity: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  object_position: [1.0, 2.0, 1.5707963]
  object_velocity: [0.1, 0.1, 0.1]
proximity:
  sensors:
    - {robot_site: left_proximal_mid, object_site: box_center}
    - {robot_site: left_distal_mid, object_site: box_center}
    - {robot_site: right_proximal_mid, object_site: box_center}
    - {robot_site: right_distal_mid, object_site: box_center}
  weight: 0.01
reachability_weight: 0.01
action:
  time_step: 0.4
  control_substeps: 1
  magnitude: [0.8, 0.8, 0.8, 1.6, 0.8, 1.6]
  multi_step: retarget   # each base step re-aims at q_robot(now) + a, as the reference's end mode
horizon: 100
planner:
  action_distribution: [1.0, 1.0, 1.0, 1.0]
learning:
  epochs: 150
sanity:
  max_abs_qpos: 100.0
  max_abs_qvel: 1000.0
