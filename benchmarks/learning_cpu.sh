#!/bin/bash
# Learning comparison on the CPU: planner demos (25 %, fixed ratio) versus pure DDPG and HER,
# several seeds, PARALLEL runs at a time. Resumable: a run folder that has summary.json is skipped.
#   TASK=box_push_friction SEEDS="0 1 2 3 4" CONFIGS="demos ddpg her80" EPOCHS=12 bash benchmarks/learning_cpu.sh
# (the default task, box_push_friction, learns within minutes; the paper's box_push has not learnt in 50 epochs
# of about 2-3 min each here: docs/learning.md)
# (N_TREES=16 and PLAN_SECONDS=900 size the demo planning run when runs/learning/<task>/plan is missing)
# Writes runs/learning/<task>/<config>_s<seed>/ (jacta-train run folders), then the curves with
# tools/learning_report.py to benchmarks/results/learning/<task>.{json,png}. PYTHON picks the interpreter
# (default .venv/bin/python); the tools run as modules of this checkout. No thread variables are needed:
# jacta-train runs torch on one CPU thread by default (torch_threads=0, docs/learning.md).
set -euo pipefail
cd "$(dirname "$0")/.."
export TASK=${TASK:-box_push_friction} EPOCHS=${EPOCHS:-12} PYTHON=${PYTHON:-.venv/bin/python}
export PYTHONPATH="$PWD${PYTHONPATH:+:$PYTHONPATH}"  # this checkout's code, also for tools/
export ROOT=runs/learning/$TASK
declare -A NODES=([box_push]=2000 [box_push_2d]=4000 [planar_hand]=12000 [spot_box_grasp]=4000 [allegro_hand]=4000
  [box_push_friction]=2000 [box_push_2d_friction]=4000 [planar_hand_flip]=12000)
if [ ! -f "$ROOT/plan/summary.json" ]; then  # demonstrations: one jacta-plan run, N_TREES trees
  "$PYTHON" -m jacta_warp.cli.plan task="$TASK" device=cpu n_trees="${N_TREES:-16}" batch_per_tree=8 max_nodes="${NODES[$TASK]}" \
    capacity="${NODES[$TASK]}" max_seconds="${PLAN_SECONDS:-900}" seed=0 quiet=true render=false out="$ROOT/plan" \
    overwrite=true
fi
run_one() {  # run_one <config> <seed>: one jacta-train run
  local args out=$ROOT/$1_s$2
  case $1 in
    demos) args="demo_strategy=fixed demo_ratio=0.25" ;;
    ddpg) args="demo_strategy=none" ;;
    her50) args="demo_strategy=none her_fraction=0.5" ;;
    her80) args="demo_strategy=none her_fraction=0.8" ;;
    *) echo "unknown config $1" >&2; return 1 ;;
  esac
  [ -f "$out/summary.json" ] && return 0
  rm -rf "$out"
  # shellcheck disable=SC2086
  "$PYTHON" -m jacta_rl.cli task="$TASK" $args demos="$ROOT/plan/demos" \
    epochs="$EPOCHS" seed="$2" device=cpu out="$out" > "$out.log" 2>&1
  tail -n 1 "$out.log"
}
export -f run_one
jobs=()
for seed in ${SEEDS:-0 1 2 3 4}; do
  for config in ${CONFIGS:-demos ddpg her80}; do jobs+=("$config $seed"); done
done
printf '%s\n' "${jobs[@]}" | xargs -P "${PARALLEL:-2}" -L 1 bash -c 'run_one "$0" "$1"'
runs=()
for job in "${jobs[@]}"; do
  read -r config seed <<< "$job"
  [ -f "$ROOT/${config}_s$seed/metrics.csv" ] && runs+=(--run "$config=$ROOT/${config}_s$seed")
done
"$PYTHON" tools/learning_report.py "${runs[@]}" --title "$TASK (CPU, $(nproc) cores)" \
  --out "benchmarks/results/learning/$TASK"
