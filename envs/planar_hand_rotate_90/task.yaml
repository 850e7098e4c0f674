# planar_hand_rotate_90: reorient the box by 90 degrees (tipping it over suffices).
# Planar-hand baseline task of the Jacta paper, Appendix C.2.2 ("Baseline comparison").
# Parameters are the planar-hand row of Table tab:task_parameters (the paper gives none of its own).
# qpos order: left_proximal, left_distal, right_proximal, right_distal, box_x, box_z, box_theta.
# Finger angles: positive = flex towards the box. Box: world x, world z of centre (m), angle (rad).
model: scene.xml
robot_joints: [left_proximal, left_distal, right_proximal, right_distal]
object_joints: [box_x, box_z, box_theta]
start:
  qpos: [0.0, 0.0, 0.0, 0.0, 0.0, 0.04, 0.0]
  qvel: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
goal:
  qpos: [0.0, 0.0, 0.0, 0.0, 0.0, 0.04, 1.5708]   # box on the floor at x = 0, turned by pi/2; finger pose irrelevant
  qvel: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
state_bounds:
  qpos_lower: [-1.0, -0.3, -1.0, -0.3, -0.12, 0.04, -0.5]
  qpos_upper: [1.2, 2.2, 1.2, 2.2, 0.12, 0.18, 2.0]
  qvel_lower: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  qvel_upper: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
distance_weights:
  robot_position: [0.0, 0.0, 0.0, 0.0]
  robot_velocity: [0.0, 0.0, 0.0, 0.0]
  object_position: [1.0, 1.0, 1.5708]
  object_velocity: [0.1, 0.1, 0.1]
proximity:
  sensors:
    - {robot_site: left_tip, object_site: box_left}
    - {robot_site: right_tip, object_site: box_right}
  weight: 0.01
reachability_weight: 0.01
action:
  time_step: 0.4
  control_substeps: 1
  magnitude: [0.4, 0.4, 0.4, 0.4]
horizon: 80
planner:
  action_distribution: [1.0, 1.0, 2.0, 2.0]
learning:
  epochs: 150
sanity:
  max_abs_qpos: 100.0
  max_abs_qvel: 1000.0
# Per-world contact / constraint-row capacity, more than twice the measured peaks (CPU, 10 s each): random
# relative actions 8 contacts / 33 rows, random absolute targets (benchmarks/measure_capacity.py "targets")
# 7 / 28 (32 worlds, benchmarks/results/capacity_cpu_20261215.json).
capacity:
  nconmax: 24
  njmax: 96
