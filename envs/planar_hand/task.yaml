# planar_hand: the paper's planar hand (Jacta paper, Appendix C). qpos order: box_x, box_z (world x, z of
# the box centre, m), box_theta (rad, about -y), right_proximal, right_distal (rad, the finger at +x, negative
# = curl up), left_proximal, left_distal (rad, the finger at -x, positive = curl up). Sources, key by key:
#   paper Table tab:task_parameters ("Planar hand"): horizon 80, p_a [1 1 2 2], Q_d,o,q = diag(1, 1, pi/2),
#     Q_p = 0.01 I, q_m = 0.01, n_epochs 150; Appendix C text: object velocity weights 0.1, robot weights 0,
#     "rotate and lift a box"; base action step 0.4 s.
#   public reference bdaiinstitute/jacta-manipulation (examples/planner/config/task/planar_hand.yml): start
#     (fingers straight, box resting on the base at x 0, z 0.2, theta 0), the goal box x [-0.1, 0.1],
#     z [0.2, 0.4], theta pi that its searches and episodes draw the goal from (nominal goal x 0.1, z 0.3,
#     theta pi), and the relative action range (2, 4, 2, 4) rad/s, i.e. alpha_max = 0.4 s x range.
#     Its start box, that searches and episodes draw the start from: box x [-0.1, 0.1], the rest nominal.
#   Multi-step actions (action.multi_step: retarget): each base step re-aims at the current robot position
#     plus the action, the reference's action end mode RELATIVE_TO_CURRENT_STATE (examples/planner/config/base.yml).
model: scene.xml
robot_joints: [right_proximal, right_distal, left_proximal, left_distal]   # the reference's actuator order
object_joints: [box_x, box_z, box_theta]
start:
  qpos: [0.0, 0.2, 0.0, 0.0, 0.0, 0.0, 0.0]
  qvel: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
start_distribution:   # start velocities: start.qvel
  seed: 0
  qpos_lower: [-0.1, 0.2, 0.0, 0.0, 0.0, 0.0, 0.0]
  qpos_upper: [0.1, 0.2, 0.0, 0.0, 0.0, 0.0, 0.0]
goal:
  qpos: [0.1, 0.3, 3.14159265, 0.0, 0.0, 0.0, 0.0]   # finger pose irrelevant (robot weight 0)
  qvel: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
goal_distribution:
  seed: 0
  qpos_lower: [-0.1, 0.2, 3.14159265, 0.0, 0.0, 0.0, 0.0]
  qpos_upper: [0.1, 0.4, 3.14159265, 0.0, 0.0, 0.0, 0.0]
state_bounds:   # sub-goal box (the reference's goal_sub_bound defaults to its goal box)
  qpos_lower: [-0.1, 0.2, 3.14159265, 0.0, 0.0, 0.0, 0.0]
  qpos_upper: [0.1, 0.4, 3.14159265, 0.0, 0.0, 0.0, 0.0]
  qvel_lower: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  qvel_upper: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
distance_weights:
  robot_position: [0.0, 0.0, 0.0, 0.0]
  robot_velocity: [0.0, 0.0, 0.0, 0.0]
  object_position: [1.0, 1.0, 1.5707963]
  object_velocity: [0.1, 0.1, 0.1]
proximity:
  sensors:
    - {robot_site: right_proximal_mid, object_site: box_center}
    - {robot_site: right_distal_mid, object_site: box_center}
    - {robot_site: left_proximal_mid, object_site: box_center}
    - {robot_site: left_distal_mid, object_site: box_center}
  weight: 0.01
reachability_weight: 0.01
action:
  time_step: 0.4
  control_substeps: 1
  magnitude: [0.8, 1.6, 0.8, 1.6]   # (2, 4, 2, 4) x 0.4 s
  multi_step: retarget   # each base step re-aims at q_robot(now) + a, as the reference's end mode
horizon: 80
planner:
  action_distribution: [1.0, 1.0, 2.0, 2.0]
learning:
  epochs: 150
sanity:
  max_abs_qpos: 100.0
  max_abs_qvel: 1000.0
