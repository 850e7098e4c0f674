# spot_ball_turn: Jacta paper, Appendix C, Table tab:task_parameters (row "Ball turn").
# qpos order: fl.hx, fl.hy, fl.kn, fr.hx, fr.hy, fr.kn, hl.hx, hl.hy, hl.kn, hr.hx, hr.hy, hr.kn (rad,
#             bosdyn joint conventions; the body lies on its back, so the feet point up),
#             ball x, y, z (m, centre), ball quaternion w, x, y, z.
# Task: turn the ball from 90 deg about y back to upright (the red marker site ball_top on top);
# rotation about the ball's own z axis and the leg pose are irrelevant.
# Start leg pose, command ranges and action magnitudes follow the Jacta reference task config
# (bdaiinstitute/jacta-manipulation, dexterity/examples/learning/config/spot_lying_ball.yml).
model: scene.xml
robot_joints: [fl.hx, fl.hy, fl.kn, fr.hx, fr.hy, fr.kn, hl.hx, hl.hy, hl.kn, hr.hx, hr.hy, hr.kn]
object_joints: [ball]
start:
  qpos: [0.45, 1.0, -1.5, -0.45, 1.0, -1.5, 0.3, 0.6, -1.35, -0.3, 0.6, -1.35,
         0.0, 0.0, 0.6897, 0.7071068, 0.0, 0.7071068, 0.0]
  qvel: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
goal:
  qpos: [0.45, 1.0, -1.5, -0.45, 1.0, -1.5, 0.3, 0.6, -1.35, -0.3, 0.6, -1.35,
         0.0, 0.0, 0.6897, 1.0, 0.0, 0.0, 0.0]   # upright; leg pose irrelevant
  qvel: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
state_bounds:
  qpos_lower: [-0.5, -0.5, -2.7929, -0.5, -0.5, -2.7929, -0.5, -0.5, -2.7929, -0.5, -0.5, -2.7929,
               -0.1, -0.1, 0.6897, 1.0, 0.0, 0.0, 0.0]
  qpos_upper: [0.5, 2.0, -0.2544, 0.5, 2.0, -0.2556, 0.5, 2.0, -0.2471, 0.5, 2.0, -0.2483,
               0.1, 0.1, 0.85, 1.0, 0.0, 0.0, 0.0]
  qvel_lower: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  qvel_upper: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
distance_weights:
  robot_position: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  robot_velocity: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  object_position: [1.0, 1.0, 1.0, 2.0, 2.0, 0.0]
  object_velocity: [0.1, 0.1, 0.1, 0.1, 0.1, 0.1]
proximity:
  sensors:
    - {robot_site: fl_foot, object_site: ball_center}
    - {robot_site: fr_foot, object_site: ball_center}
    - {robot_site: hl_foot, object_site: ball_center}
    - {robot_site: hr_foot, object_site: ball_center}
  weight: 0.1
reachability_weight: 0.1
action:
  time_step: 0.4
  control_substeps: 1
  magnitude: [0.4, 0.4, 0.4, 0.4, 0.4, 0.4, 0.4, 0.4, 0.4, 0.4, 0.4, 0.4]
horizon: 75
planner:
  action_distribution: [2.0, 1.0, 3.0, 3.0]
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
