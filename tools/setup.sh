#!/bin/bash
# Creates .venv in the repository root and installs jacta-warp with its dev tools (idempotent).
set -euo pipefail
cd "$(dirname "$0")/.."
python3 -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q -e '.[dev]'
echo "setup: jacta-warp installed in .venv ($(.venv/bin/python -c 'import jacta_warp, torch, warp; print("torch", torch.__version__, "warp", warp.config.version)'))"
