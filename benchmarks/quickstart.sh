#!/bin/bash
# The README's quick-start plan, jacta-plan task=planar_hand device=cpu max_nodes=3000, once per seed of SEEDS
# (default "0 1 2 3"; 0 is jacta-plan's default, so seed 0 is the quick start itself). Each run folder goes to
# runs/quickstart/seed_<s>/ (RUNS moves it); its summary.json, progress.png and best_path.gif are copied to
# benchmarks/results/quickstart/seed_<s>/ (RESULTS moves that). PYTHON picks the interpreter (.venv/bin/python).
set -euo pipefail
cd "$(dirname "$0")/.."
for seed in ${SEEDS:-0 1 2 3}; do
  out=${RUNS:-runs/quickstart}/seed_$seed
  results=${RESULTS:-benchmarks/results/quickstart}/seed_$seed
  "${PYTHON:-.venv/bin/python}" -m jacta_warp.cli.plan task=planar_hand device=cpu max_nodes=3000 seed="$seed" quiet=true \
    out="$out" overwrite=true
  mkdir -p "$results"
  cp "$out/summary.json" "$out/progress.png" "$results/"
  if [ -f "$out/best_path.gif" ]; then cp "$out/best_path.gif" "$results/"; fi
done
