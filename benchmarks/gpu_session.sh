#!/bin/bash
# One GPU lease in phases, each sized to fit one device call (600 s): run from the repository root on the
# GPU machine after the stack is installed (../shared/device/README.md). Every step has its own timeout so a
# slow step cannot cost the results of the others; everything lands under $OUT.
#   PHASE=check   pytest -m gpu (GPU against float64 MuJoCo), sim + jacobian sections, default tasks
#   PHASE=robot   jacta-plan, 5 trees x 512 chains, on the four robot tasks and the planar-hand throw
#   PHASE=train   jacta-train to success on box_push and planar_hand (demos carried along, TRAIN_TASKS),
#                 then the env section (frames/s against raw steps/s)
#   PHASE=scale   jacta-train box_push to success, planner + solution + env sections (box_push,
#                 planar_hand), sim/jacobian/planner sections (robot tasks)
set -uo pipefail
export PYTHONUNBUFFERED=1 PYTHONPATH=$PWD:/tmp/site
out=${OUT:-/tmp/jacta_out}
mkdir -p "$out"
bench() { python3 tools/benchmark_scaling.py --device cuda --baseline-threads "$(nproc)" --out "$out" "$@"; }
plan() {  # plan <task> <max_seconds> [extra overrides]
  local task=$1 seconds=$2
  shift 2
  timeout $((seconds + 200)) python3 -m jacta_warp.cli.plan task="$task" device=cuda n_trees=5 batch_per_tree=512 \
    capacity=200000 max_nodes=200000 max_seconds="$seconds" progress_threshold=0.95 seed=1 quiet=true \
    render=false out="$out/planner_cuda/$task" "$@" 2>&1 | tail -n 5
}
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv | tee "$out/gpu.txt"
case "${PHASE:?set PHASE=check, robot, train or scale}" in
  check)
    timeout 280 python3 -m pytest -q -m gpu -p no:cacheprovider tests 2>&1 | tee "$out/gpu_tests.log" | tail -n 15
    timeout 250 bench --sections sim,jacobian --nworlds 1,1024,8192,32768 --jacobian-nodes 16,1024,16384 \
      --repeats 3 --warmup 1 --tag cuda_check 2>&1 | tail -n 40
    ;;
  robot)
    for task in ${ROBOT_TASKS:-spot_ball_turn spot_box_grasp allegro_hand spot_stool_lift}; do
      plan "$task" "${ROBOT_SECONDS:-40}"
    done
    plan planar_hand_throw "${THROW_SECONDS:-60}" goal_bias=0.5 beta_max=0.4  # as planner_cpu_acceptance.sh
    ;;
  train)
    for task in ${TRAIN_TASKS:-box_push planar_hand}; do
      demos=runs/learning/$task/plan/demos
      [ -d "$demos" ] && timeout "${TRAIN_SECONDS:-150}" python3 -m jacta_rl.cli task="$task" demos="$demos" \
        device=cuda quiet=true out="$out/train_cuda/$task" 2>&1 | tail -n 2
    done
    timeout 150 bench --sections env --tasks box_push,planar_hand --nworlds 1024,8192 --env-steps 50 --repeats 3 \
      --warmup 1 --tag cuda_env 2>&1 | tail -n 12
    ;;
  scale)
    # jacta-train to evaluation success 1.0 on the GPU (Table 3 settings; demos carried along)
    demos=${DEMOS:-runs/learning/box_push/plan/demos}
    [ -d "$demos" ] && timeout 240 python3 -m jacta_rl.cli task=box_push demos="$demos" epochs=10 device=cuda \
      out="$out/train_cuda/box_push" 2>&1 | tail -n 2
    timeout 200 bench --sections planner,solution,env --tasks box_push,planar_hand --planner-slots 512,2048,8192 \
      --planner-ticks 10 --solution-seconds 20 --nworlds 1024,8192 --env-steps 50 --repeats 3 --warmup 1 \
      --tag cuda_planner 2>&1 | tail -n 25
    timeout 150 bench --sections sim,jacobian,planner --tasks robot --nworlds 1024,8192 --jacobian-nodes 1024 \
      --planner-slots 2048 --planner-ticks 10 --repeats 3 --warmup 1 --tag cuda_robot 2>&1 | tail -n 25
    ;;
esac
