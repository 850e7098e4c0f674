#!/bin/bash
# Runs on the GPU machine from the repository root, after the stack is installed there
# (../shared/device/README.md): the GPU correctness tests, then the scaling benchmark.
# Usage: SECTIONS=sim,jacobian bash benchmarks/run_gpu.sh   (writes logs and results under $OUT)
set -euo pipefail
export PYTHONUNBUFFERED=1 PYTHONPATH=$PWD:/tmp/site
out=${OUT:-/tmp/jacta_out}
mkdir -p "$out"
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv | tee "$out/gpu.txt"
if [ "${SKIP_TESTS:-0}" != 1 ]; then
  python3 -m pytest -q -m gpu -p no:cacheprovider tests 2>&1 | tee "$out/gpu_tests.log"
fi
python3 benchmarks/benchmark_scaling.py --device cuda --sections "${SECTIONS:-sim,jacobian}" \
  --baseline-threads "$(nproc)" --out "$out" --tag "${TAG:-cuda}" ${EXTRA_ARGS:-} 2>&1 | tee "$out/benchmark.log"
