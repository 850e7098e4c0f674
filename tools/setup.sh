#!/bin/bash
# Creates .venv in the repository root and installs jacta-warp with its dev tools (idempotent).
set -euo pipefail
cd "$(dirname "$0")/.."
# Offscreen OpenGL (EGL/OSMesa from Debian) for MuJoCo's renderer; without it jacta-plan says "not rendered".
if command -v apt-get >/dev/null && [ "$(id -u)" = 0 ] && ! ldconfig -p | grep libEGL_mesa >/dev/null; then
  (apt-get update -qq && apt-get install -y -qq --no-install-recommends libegl1 libegl-mesa0 libgl1 libosmesa6) \
    >/dev/null 2>&1 || echo "setup: offscreen GL libraries not installed; rendering will be skipped"
fi
python3 -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q -e '.[dev]'
echo "setup: jacta-warp installed in .venv ($(.venv/bin/python -c 'import jacta_warp, torch, warp; print("torch", torch.__version__, "warp", warp.config.version)'))"
