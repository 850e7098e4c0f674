# spot_box_grasp: Jacta paper, Appendix C, Table tab:task_parameters (row "Box grasp").
# qpos order: arm0.sh0, arm0.sh1, arm0.el0, arm0.el1, arm0.wr0, arm0.wr1, arm0.f1x (rad, bosdyn joint
#             zero = arm stretched forward; f1x 0 = gripper closed, < 0 open),
#             box x, y, z (m, centre; the box stands 1 m in front of the body centre), box quaternion w, x, y, z.
# Task: grasp the handle and lift the box by 0.2 m; box orientation and the arm pose are irrelevant.
# Start arm pose, command ranges and action magnitudes follow the Jacta reference task config
# (bdaiinstitute/jacta-manipulation, dexterity/examples/learning/config/spot_standing_box_lift.yml).
model: scene.xml
robot_joints: [arm0.sh0, arm0.sh1, arm0.el0, arm0.el1, arm0.wr0, arm0.wr1, arm0.f1x]
object_joints: [box]
start:
  qpos: [0.0, -1.2, 2.4, 0.0, -1.2, 0.0, -1.0, 1.0, 0.0, 0.25, 1.0, 0.0, 0.0, 0.0]
  qvel: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
goal:
  qpos: [0.0, -1.2, 2.4, 0.0, -1.2, 0.0, -1.0, 1.0, 0.0, 0.45, 1.0, 0.0, 0.0, 0.0]   # lift 0.2 m
  qvel: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
state_bounds:
  qpos_lower: [-1.5, -2.0, 0.1, -0.1, -1.5, -0.1, -1.545, 0.9, -0.1, 0.35, 1.0, 0.0, 0.0, 0.0]
  qpos_upper: [1.5, 0.05, 3.0, 0.1, 1.5, 0.1, 0.0, 1.1, 0.1, 0.55, 1.0, 0.0, 0.0, 0.0]
  qvel_lower: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  qvel_upper: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
distance_weights:
  robot_position: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  robot_velocity: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  object_position: [1.0, 1.0, 10.0, 0.0, 0.0, 0.0]
  object_velocity: [0.1, 0.1, 0.1, 0.1, 0.1, 0.1]
proximity:
  sensors:
    - {robot_site: gripper, object_site: handle}
  weight: 0.01
reachability_weight: 0.01
action:
  time_step: 0.4
  control_substeps: 1
  magnitude: [0.3, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5]
horizon: 50
planner:
  action_distribution: [0.0, 1.0, 1.0, 1.0]
learning:
  epochs: 300
sanity:
  max_abs_qpos: 100.0
  max_abs_qvel: 1000.0
# Per-world capacity of the batched simulator: peaks measured under random actions and random-target
# swings (benchmarks/measure_capacity.py, benchmarks/results/capacity_cpu_*.json) were <= 8 contacts and
# 32 constraint rows per world; these leave about 3x for contact-rich planner states.
capacity:
  nconmax: 24
  njmax: 96
