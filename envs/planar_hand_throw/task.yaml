# planar_hand_throw: throw the box onto the shelf.
# Planar-hand baseline task of the Jacta paper, Appendix C.2.2 ("Baseline comparison"), on the paper's planar
# hand (envs/planar_hand_flip). Parameters are the planar-hand row of Table tab:task_parameters (the paper gives
# none of its own) except two: the goal is a place ("throw the box into a desired location"), so the angle
# the box lands at is free (weight 0); and one action may swing a finger through its whole range
# (magnitude = joint range, rad), since a throw needs a fast swing that a 0.5 rad step cannot give (with
# 0.5, on a draft of this scene with the shelf 0.1 m further out, 5 trees x 8000 nodes only slid the box
# along the finger, to x <= 0.42 m). The varying step size still scales actions down for fine moves.
# Success (Eq. 1) is the box at rest on the shelf: the goal is the middle of the shelf, a box lying anywhere
# wholly on it (or standing within 0.15 m of the middle) is within 0.16 m of the goal, 0.14 of the start
# distance (1.15 m); a box overhanging the edge or left on the fingers is not (tests/test_tasks_hands.py).
success_threshold: 0.14
# qpos order: left_proximal, left_distal, right_proximal, right_distal, box_x, box_z, box_theta.
# Finger angles: positive = curl up towards the box. Box: world x, world z of centre (m), angle (rad).
model: scene.xml
robot_joints: [left_proximal, left_distal, right_proximal, right_distal]
object_joints: [box_x, box_z, box_theta]
start:
  qpos: [0.0, 0.0, 0.0, 0.0, 0.0, 0.2, 0.0]
  qvel: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
goal:
  qpos: [0.0, 0.0, 0.0, 0.0, 1.15, 0.15, 1.5707963]   # lying on its side mid-shelf; finger pose irrelevant
  qvel: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
state_bounds:
  qpos_lower: [0.0, 0.0, 0.0, 0.0, -0.15, 0.15, -3.2]
  qpos_upper: [1.57, 2.4, 1.57, 2.4, 1.4, 0.6, 3.2]
  qvel_lower: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  qvel_upper: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
distance_weights:
  robot_position: [0.0, 0.0, 0.0, 0.0]
  robot_velocity: [0.0, 0.0, 0.0, 0.0]
  object_position: [1.0, 1.0, 0.0]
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
  magnitude: [1.57, 2.4, 1.57, 2.4]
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
# were 11 contacts and 44 constraint rows per world; these leave 2x.
capacity:
  nconmax: 24
  njmax: 96
