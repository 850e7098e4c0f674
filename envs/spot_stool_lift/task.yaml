# spot_stool_lift: Jacta paper, Appendix C, Table tab:task_parameters (row "Stool lift").
# qpos order: spot1/arm0.sh0 .. spot1/arm0.f1x, spot2/arm0.sh0 .. spot2/arm0.f1x (rad, bosdyn joint
#             conventions; f1x held closed by its command range -0.05 .. 0),
#             stool x, y, z (m, origin 0.365 m above the floor when upright), stool quaternion w, x, y, z.
# Task: lift the stool, lying on its side (legs along x, between the robots), upright; rotation about the
# stool's own z axis and the arm poses are irrelevant.
# Dimensions: state 41 = observation 82, not the 84 of Table tab:timings (see scene.xml).
# Command ranges and action magnitudes follow the Jacta reference task config (bdaiinstitute/
# jacta-manipulation, dexterity/examples/learning/config/spot_bimanual_stool_lift.yml), with sh1 and el0
# widened (to 0.5 and 2.6 rad) so the arms reach under the stool; the start pose holds the grippers
# above the stool.
model: scene.xml
robot_joints: [spot1/arm0.sh0, spot1/arm0.sh1, spot1/arm0.el0, spot1/arm0.el1, spot1/arm0.wr0, spot1/arm0.wr1,
               spot1/arm0.f1x, spot2/arm0.sh0, spot2/arm0.sh1, spot2/arm0.el0, spot2/arm0.el1, spot2/arm0.wr0,
               spot2/arm0.wr1, spot2/arm0.f1x]
object_joints: [stool]
start:
  qpos: [0.0, -0.8, 2.0, 0.0, -0.6, 0.0, -0.02, 0.0, -0.8, 2.0, 0.0, -0.6, 0.0, -0.02,
         -0.0129, 0.0, 0.1613, 0.7333, 0.0, 0.6799, 0.0]
  qvel: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
goal:
  qpos: [0.0, -0.8, 2.0, 0.0, -0.6, 0.0, -0.02, 0.0, -0.8, 2.0, 0.0, -0.6, 0.0, -0.02,
         0.0, 0.0, 0.365, 1.0, 0.0, 0.0, 0.0]   # upright; arm poses irrelevant
  qvel: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
state_bounds:
  qpos_lower: [-0.7, -1.0, 0.1, -0.1, -1.5, -0.1, -0.05, -0.7, -1.0, 0.1, -0.1, -1.5, -0.1, -0.05,
               -0.2, -0.2, 0.365, 1.0, 0.0, 0.0, 0.0]
  qpos_upper: [0.7, 0.5, 2.6, 0.1, 1.5, 0.1, 0.0, 0.7, 0.5, 2.6, 0.1, 1.5, 0.1, 0.0,
               0.2, 0.2, 0.365, 1.0, 0.0, 0.0, 0.0]
  qvel_lower: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  qvel_upper: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
distance_weights:
  robot_position: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  robot_velocity: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  object_position: [1.0, 1.0, 1.0, 2.0, 2.0, 0.0]
  object_velocity: [0.1, 0.1, 0.1, 0.1, 0.1, 0.1]
proximity:
  sensors:
    # grippers to a point under the seat between the legs, where pushing up turns the stool upright
    - {robot_site: spot1/gripper, object_site: lift}
    - {robot_site: spot2/gripper, object_site: lift}
  weight: 1.0
reachability_weight: 0.1
action:
  time_step: 0.4
  control_substeps: 1
  magnitude: [0.2, 0.4, 0.5, 0.6, 0.7, 0.7, 0.05, 0.2, 0.4, 0.5, 0.6, 0.7, 0.7, 0.05]
horizon: 75
planner:
  action_distribution: [1.0, 1.0, 1.0, 1.0]
learning:
  epochs: 300
sanity:
  max_abs_qpos: 100.0
  max_abs_qvel: 1000.0
# Per-world capacity of the batched simulator: peaks measured under random actions and random-target
# swings (benchmarks/measure_capacity.py, benchmarks/results/capacity_cpu_*.json) were <= 10 contacts and
# 41 constraint rows per world; these leave about 3x for two arms pressing on the stool.
capacity:
  nconmax: 32
  njmax: 128
