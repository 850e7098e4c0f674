# floating_hand_quarter_turn: our earlier variant of the paper's floating hand (envs/floating_hand): a palm-down hand with thin fingers picking an 8 cm box off the floor, fixed goal shift 0.2 m + lift 0.1 m + quarter turn; kept with its committed results.
# Originally: Jacta paper, Appendix C, Table tab:task_parameters (row "Floating hand").
# qpos order: wrist_x, wrist_z, left_proximal, left_distal, right_proximal, right_distal,
#             box_x, box_z, box_theta.
# Wrist: world x, z of the palm (m). Finger angles: positive = flex towards the box.
# Box: world x, z of centre (m), angle (rad).
model: scene.xml
robot_joints: [wrist_x, wrist_z, left_proximal, left_distal, right_proximal, right_distal]
object_joints: [box_x, box_z, box_theta]
start:
  qpos: [0.0, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.04, 0.0]
  qvel: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
goal:
  qpos: [0.0, 0.3, 0.0, 0.0, 0.0, 0.0, 0.2, 0.14, 1.5708]   # shift +0.2, lift 0.1, turn pi/2; hand pose irrelevant
  qvel: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
state_bounds:
  qpos_lower: [-0.4, 0.22, -1.0, -0.3, -1.0, -0.3, -0.3, 0.04, -1.8]
  qpos_upper: [0.6, 0.55, 1.2, 2.2, 1.2, 2.2, 0.5, 0.3, 1.8]
  qvel_lower: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  qvel_upper: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
distance_weights:
  robot_position: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  robot_velocity: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  object_position: [1.0, 2.0, 1.5708]
  object_velocity: [0.1, 0.1, 0.1]
# Both fingertips are drawn to the box centre, which does not turn with the box (as in the paper's
# floating hand). Until 2026-12-20 they aimed at box_left / box_right, fixed in the box frame: after the
# quarter turn those sit on the top and bottom faces, and 16 of 24 trees stalled at progress 0.929, the box
# rolled on the floor but not lifted (benchmarks/results/planner_cpu/ACCEPTANCE_backends.md).
proximity:
  sensors:
    - {robot_site: left_tip, object_site: box_center}
    - {robot_site: right_tip, object_site: box_center}
  weight: 0.01
reachability_weight: 0.01
action:
  time_step: 0.4
  control_substeps: 1
  magnitude: [0.2, 0.2, 0.4, 0.4, 0.4, 0.4]
horizon: 100
planner:
  action_distribution: [1.0, 1.0, 1.0, 1.0]
learning:
  epochs: 150
sanity:
  max_abs_qpos: 100.0
  max_abs_qvel: 1000.0
