#!/bin/bash
# One GPU lease in phases, each sized to fit one device call (600 s): run from the repository root on the
# GPU machine after the stack is installed (../shared/device/README.md). Every step has its own timeout so a
# slow step cannot cost the results of the others. Results are written under /tmp/jacta_out/<phase> (kept
# while the machine stays warm, so train can reuse demos planned earlier; JACTA_OUT moves that folder) and
# packed, without the large search/ and demos/ folders, into one archive $OUT/<phase>.tgz (the device tool
# returns at most 8 files).
#   PHASE=check   pytest -m gpu (GPU against float64 MuJoCo), sim + jacobian sections, default tasks
#   PHASE=robot   jacta-plan, 5 trees x 512 chains, on the four robot tasks and the planar-hand throw,
#                 then the sim/jacobian/planner sections on the robot tasks
#   PHASE=learner the learner's GPU tests, then the train section (one update, one cycle's collection and one
#                 paper-recipe epoch per update mode, beside the plain PyTorch floor; benchmarks/benchmark_learner.py)
#   PHASE=train   jacta-train with the paper's recipe and recipe=wide, at most TRAIN_SECONDS each (stops at success),
#                 on TRAIN_TASKS (default box_push_friction; demos carried along under runs/learning/<task>/plan/demos,
#                 else planned on the machine's CPU first), then the env section (frames/s against raw steps/s)
#   PHASE=scale   planner section (up to 32768 chains; SCALE_SECONDS, default 330), then the solution
#                 section (SOLUTION_SECONDS, default 200) on box_push and planar_hand; each section's JSON
#                 keeps the rows measured before its time limit
# DRY_RUN=1 runs nothing: each step prints "step <seconds> <command>" (tests/benchmarks/test_gpu_session.py
# checks every phase's commands on the CPU).
set -uo pipefail
export PYTHONUNBUFFERED=1 PYTHONPATH=$PWD:/tmp/site
: "${PHASE:?set PHASE=check, robot, learner, train or scale}"
root=${JACTA_OUT:-/tmp/jacta_out}
out=$root/$PHASE
mkdir -p "$out"
dry() { [ "${DRY_RUN:-0}" = 1 ]; }
step() {  # step <seconds> <program> [args]: the program (not a shell function) under its own time limit
  local seconds=$1
  shift
  if dry; then
    echo "step $seconds ${*@Q}"
  else
    timeout "$seconds" "$@"
  fi
}
pack() { [ -n "${OUT:-}" ] && ! dry && tar czf "$OUT/$PHASE.tgz" --exclude=search --exclude=demos -C "$root" "$PHASE"; }
trap pack EXIT
bench=(python3 benchmarks/benchmark_scaling.py --device cuda --baseline-threads "$(nproc)" --out "$out")
plan() {  # plan <task> <max_seconds> [extra overrides]
  local task=$1 seconds=$2
  shift 2
  step $((seconds + 200)) python3 -m jacta_warp.cli.plan task="$task" device=cuda n_trees=5 batch_per_tree=512 \
    capacity=200000 max_nodes=200000 max_seconds="$seconds" progress_threshold=0.95 seed=1 quiet=true \
    render=false out="$out/planner_cuda/$task" overwrite=true "$@" 2>&1 | tail -n 5
}
dry || nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv | tee "$out/gpu.txt"
case "$PHASE" in
  check)
    step 280 python3 -m pytest -q -m gpu -p no:cacheprovider tests 2>&1 | tee "$out/gpu_tests.log" | tail -n 15
    step 250 "${bench[@]}" --sections sim,jacobian --nworlds 1,1024,8192,32768 --jacobian-nodes 16,1024,16384 \
      --repeats 3 --warmup 1 --tag cuda_check 2>&1 | tail -n 40
    ;;
  robot)
    for task in ${ROBOT_TASKS:-spot_ball_turn spot_box_grasp allegro_hand spot_stool_lift}; do
      plan "$task" "${ROBOT_SECONDS:-40}"
    done
    plan planar_hand_throw "${THROW_SECONDS:-60}" goal_bias=0.5 beta_max=0.4  # as planner_cpu_acceptance.sh
    step 150 "${bench[@]}" --sections sim,jacobian,planner --tasks robot --nworlds 1024,8192 --jacobian-nodes 1024 \
      --planner-slots 2048 --planner-ticks 10 --repeats 3 --warmup 1 --tag cuda_robot 2>&1 | tail -n 25
    ;;
  learner)
    step 200 python3 -m pytest -q -m gpu -p no:cacheprovider tests/rl/test_update.py tests/rl/test_train_devices.py \
      2>&1 | tee "$out/gpu_tests_learner.log" | tail -n 15
    step 380 "${bench[@]}" --sections train --train-modes auto,eager,fused --train-rounds 1 --repeats 3 \
      --tag cuda_train 2>&1 | tail -n 12
    ;;
  train)
    for task in ${TRAIN_TASKS:-box_push_friction}; do
      demos=runs/learning/$task/plan/demos
      if [ ! -d "$demos" ]; then
        demos=$out/planner_cpu/$task/demos
        step 150 python3 -m jacta_warp.cli.plan task="$task" device=cpu n_trees=16 batch_per_tree=8 max_nodes=2000 \
          capacity=2000 seed=0 quiet=true render=false out="$out/planner_cpu/$task" overwrite=true 2>&1 | tail -n 2
      fi
      for recipe in paper wide; do
        if [ -d "$demos" ] || dry; then
          step "${TRAIN_SECONDS:-120}" python3 -m jacta_rl.cli task="$task" demos="$demos" device=cuda recipe="$recipe" \
            quiet=true out="$out/train_cuda/${task}_$recipe" overwrite=true 2>&1 | tail -n 2
        fi
      done
    done
    step 150 "${bench[@]}" --sections env --tasks box_push,planar_hand --nworlds 1024,8192 --env-steps 50 --repeats 3 \
      --warmup 1 --tag cuda_env 2>&1 | tail -n 12
    ;;
  scale)
    step "${SCALE_SECONDS:-330}" "${bench[@]}" --sections planner --tasks box_push,planar_hand \
      --planner-slots 512,2048,8192,32768 --planner-ticks 10 --repeats 3 --warmup 1 --tag cuda_planner 2>&1 | tail -n 20
    step "${SOLUTION_SECONDS:-200}" "${bench[@]}" --sections solution --tasks box_push,planar_hand --solution-seconds 20 \
      --repeats 3 --warmup 1 --tag cuda_solution 2>&1 | tail -n 8
    ;;
  *)
    echo "gpu_session.sh: unknown PHASE=$PHASE (check, robot, learner, train or scale)" >&2
    exit 2
    ;;
esac
