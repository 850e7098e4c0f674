# allegro_hand: Jacta paper, Appendix C, Table tab:task_parameters (row "Allegro hand"): turn the cube
# resting on the palm by pi about the upright z-axis.
# qpos order (nq 25): wrist_pitch, wrist_roll, index_0..3, middle_0..3, ring_0..3, thumb_0..3 (rad),
#   cube x, y, z (m, world), cube quaternion w, x, y, z. nv 24: 18 joint rates, cube linear and
#   angular velocity (the free joint's tangent space: position 3, rotation vector 3).
# Start: fingers curled towards the cube, thumb opposed, cube settled on the palm.
model: scene.xml
robot_joints: [wrist_pitch, wrist_roll, index_0, index_1, index_2, index_3, middle_0, middle_1, middle_2,
               middle_3, ring_0, ring_1, ring_2, ring_3, thumb_0, thumb_1, thumb_2, thumb_3]
object_joints: [cube]
start:
  qpos: [0.0, 0.0, 0.0, 0.3, 1.2, 0.8, 0.0, 0.3, 1.2, 0.8, 0.0, 0.3, 1.2, 0.8, 0.5, 0.6, 1.2, 0.8,
         -0.015, 0.0, 0.041, 1.0, 0.0, 0.0, 0.0]
  qvel: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
         0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
goal:
  # same cube position, turned by pi about world z (quaternion w, x, y, z = 0, 0, 0, 1); hand pose irrelevant
  qpos: [0.0, 0.0, 0.0, 0.3, 1.2, 0.8, 0.0, 0.3, 1.2, 0.8, 0.0, 0.3, 1.2, 0.8, 0.5, 0.6, 1.2, 0.8,
         -0.015, 0.0, 0.041, 0.0, 0.0, 0.0, 1.0]
  qvel: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
         0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
state_bounds:
  # joint ranges for the hand; cube within 2.5 cm of its start on the palm, any yaw in [0, pi]
  # (w and z drawn in [0, 1], then normalised)
  qpos_lower: [-0.15, -0.15, -0.47, -0.196, -0.174, -0.227, -0.47, -0.196, -0.174, -0.227,
               -0.47, -0.196, -0.174, -0.227, 0.263, -0.105, -0.189, -0.162,
               -0.04, -0.025, 0.041, 0.0, 0.0, 0.0, 0.0]
  qpos_upper: [0.15, 0.15, 0.47, 1.61, 1.709, 1.618, 0.47, 1.61, 1.709, 1.618,
               0.47, 1.61, 1.709, 1.618, 1.396, 1.163, 1.644, 1.719,
               0.01, 0.025, 0.041, 1.0, 0.0, 0.0, 1.0]
  qvel_lower: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
               0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  qvel_upper: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
               0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
# The cube must stay on the hand: a planner node whose cube centre sinks below 2 cm (resting flat on the palm it
# is at 4.1 cm; below 2 cm it is falling past the palm's edge) or leaves x [-0.15, 0.2], y [-0.15, 0.15] is
# invalid. Without it a cube turned upside down while it fell off the palm (turns about the cube's x and y
# weigh 1, about z 10) counted as up to 0.62 of the way to the goal, and searches stopped there (issue 30).
object_bounds:
  qpos_lower: [-0.15, -0.15, 0.02, -1.0, -1.0, -1.0, -1.0]
  qpos_upper: [0.2, 0.15, 0.3, 1.0, 1.0, 1.0, 1.0]
distance_weights:
  robot_position: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  robot_velocity: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  object_position: [100.0, 100.0, 100.0, 1.0, 1.0, 10.0]   # x, y, z; rotation vector (body frame)
  object_velocity: [0.1, 0.1, 0.1, 0.1, 0.1, 0.1]
proximity:
  sensors:
    - {robot_site: index_tip, object_site: cube_center}
    - {robot_site: middle_tip, object_site: cube_center}
    - {robot_site: ring_tip, object_site: cube_center}
    - {robot_site: thumb_tip, object_site: cube_center}
  weight: 0.01
reachability_weight: 0.01
action:
  time_step: 0.4
  control_substeps: 1
  # wrist 0.2 rad, fingers 1.0 rad (relative position commands; a = direction o magnitude, so a random unit
  # direction in 18 dimensions moves a finger joint by up to about 0.5 rad). The reference scales an action until
  # its largest component reaches 0.2 rad (wrist) or 0.63 rad (fingers): these give joint motions of its size.
  # At 0.1 / 0.4 rad the cube turned 42-89 deg in 300 nodes per tree, at 0.2 / 1.0 72-133 deg (issue 30).
  magnitude: [0.2, 0.2, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
horizon: 50
planner:
  action_distribution: [1.0, 3.0, 2.0, 2.0]
learning:
  epochs: 300
sanity:
  max_abs_qpos: 100.0
  max_abs_qvel: 1000.0
# Per-world contact / constraint-row capacity, about twice the measured peaks (CPU, 32 worlds, 10 s each):
# random relative actions 10 contacts / 40 rows; random absolute targets (benchmarks/measure_capacity.py
# "targets") 13 / 52.
capacity:
  nconmax: 32
  njmax: 128
