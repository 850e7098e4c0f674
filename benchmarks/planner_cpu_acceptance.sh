#!/bin/bash
# Planner acceptance on the CPU: 5 independent trees per task (the "5 seeds"), budgets per task.
# TASKS="planar_hand_rotate_90 planar_hand_throw" MAX_SECONDS=900 bash benchmarks/planner_cpu_acceptance.sh
# PYTHON=/path/to/python picks the interpreter (default .venv/bin/python); BACKEND=warp picks the simulator (default auto: on the CPU, MuJoCo's threaded rollout; jacta_warp/backends.py).
# SEED=2 runs other trees (default 1, the committed runs' seed); RUNS and RESULTS move the two folders below.
# Writes runs/acceptance/<task>/ and copies summary.json, progress.png, best_path.gif to
# benchmarks/results/planner_cpu/<task>/.
set -euo pipefail
cd "$(dirname "$0")/.."
declare -A NODES=([box_push]=2000 [box_push_2d]=4000 [planar_hand]=6000 [floating_hand]=6000
  [box_push_friction]=2000 [box_push_2d_friction]=4000 [planar_hand_flip]=12000 [floating_hand_quarter_turn]=6000
  [planar_hand_rotate_90]=3000 [planar_hand_rotate_180]=6000 [planar_hand_throw]=8000
  [spot_box_grasp]=4000 [spot_ball_turn]=4000 [spot_stool_lift]=4000 [allegro_hand]=4000)
# the throw: half the goal switches pick a sampled goal (goal_bias) and node selection is less greedy
# (beta_max 0.4, configs/planner.yaml), which keeps trees trying launches from the palm instead of
# re-expanding a box tipped onto the right finger (goal_bias 0.5 alone, 16000 nodes: 0 and 1 of 5 trees)
# planar_hand_flip: the configuration of its committed result (6 trees, 12000 nodes, 900 s, seed 0, solved at 0.96)
declare -A EXTRA=([planar_hand_throw]="goal_bias=0.5 beta_max=0.4"
  [planar_hand_flip]="n_trees=6 seed=0 max_seconds=900 progress_threshold=0.96 render=false")
for task in ${TASKS:-box_push box_push_2d planar_hand floating_hand}; do
  out=${RUNS:-runs/acceptance}/$task
  results=${RESULTS:-benchmarks/results/planner_cpu}/$task
  ${PYTHON:-.venv/bin/python} -m jacta_warp.cli.plan task=$task device=cpu n_trees=5 batch_per_tree=8 max_nodes=${NODES[$task]} \
    capacity=${NODES[$task]} max_seconds=${MAX_SECONDS:-1800} seed=${SEED:-1} backend=${BACKEND:-auto} quiet=true out=$out \
    overwrite=true ${EXTRA[$task]:-}
  mkdir -p $results
  cp $out/summary.json $out/progress.png $results/
  [ -f $out/best_path.gif ] && cp $out/best_path.gif $results/ || true
done
