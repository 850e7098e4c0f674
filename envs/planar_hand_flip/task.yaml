# planar_hand_flip: our earlier, harder variant of the paper's planar hand (envs/planar_hand): one fixed goal, lift 0.1 m + shift 0.1 m + turn over; kept with its committed results.
# Originally: Jacta paper, Appendix C, Table tab:task_parameters (row "Planar hand").
# qpos order: left_proximal, left_distal, right_proximal, right_distal, box_x, box_z, box_theta.
# Finger angles: positive = curl up towards the box. Box: world x, world z of centre (m), angle (rad).
# Start and goal follow the Jacta reference planner config (bdaiinstitute/jacta-manipulation,
# dexterity/examples/planner/config/planar_hand.yml): the box stands on the hand at z = 0.2 m and is
# to be lifted to z = 0.3 m, moved to x = 0.1 m and turned over (pi); finger pose irrelevant.
model: scene.xml
robot_joints: [left_proximal, left_distal, right_proximal, right_distal]
object_joints: [box_x, box_z, box_theta]
start:
  qpos: [0.0, 0.0, 0.0, 0.0, 0.0, 0.2, 0.0]
  qvel: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
goal:
  qpos: [0.0, 0.0, 0.0, 0.0, 0.1, 0.3, 3.14159265]
  qvel: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
state_bounds:
  qpos_lower: [0.0, 0.0, 0.0, 0.0, -0.15, 0.2, -3.2]
  qpos_upper: [1.57, 2.4, 1.57, 2.4, 0.15, 0.4, 3.2]
  qvel_lower: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  qvel_upper: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
distance_weights:
  robot_position: [0.0, 0.0, 0.0, 0.0]
  robot_velocity: [0.0, 0.0, 0.0, 0.0]
  object_position: [1.0, 1.0, 1.5708]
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
  magnitude: [0.5, 0.5, 0.5, 0.5]
horizon: 80
planner:
  action_distribution: [1.0, 1.0, 2.0, 2.0]
learning:
  epochs: 150
sanity:
  max_abs_qpos: 100.0
  max_abs_qvel: 1000.0
# Per-world capacity of the batched simulator: under 10 s of random relative actions and of random-target
# swings (32 worlds, benchmarks/measure_capacity.py, benchmarks/results/capacity_cpu_20261215.json) the peaks
# were 10 contacts and 41 constraint rows per world; these leave more than 2x.
capacity:
  nconmax: 24
  njmax: 96
