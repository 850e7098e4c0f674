# Planner defaults (jacta_warp/planner/config.py documents every key). Override at the CLI:
#   jacta-plan task=planar_hand n_trees=8 batch_per_tree=256 device=cuda
n_trees: 4
batch_per_tree: 32
capacity: 20000
max_nodes: 20000
max_seconds: 600.0
checkpoint_seconds: 120.0
progress_threshold: 0.99
goal_bias: 1.0
n_goals: 30
iterations_per_goal: 30
beta_min: 0.2
beta_max: 1.2
extension_horizon_max: 10.0
k_max: 3
reachability_min: 0.001
demo_mode: best
seed: 0
device: auto
backend: auto
