"""Resumable experiment units and the provenance every result file carries.

A unit is one (task, setting, seed) run: a planner search, a jacta-plan demo run or a jacta-train run.
Its folder under the runs root is named by a digest of everything that determines it (the task's
content digest ``Task.digest``, its full configuration, the device), so an experiment that asks for a
unit another experiment already ran reuses it, and a changed task or configuration gets a new unit
instead of a stale one.
Code changes do not change digests: after a planner or learner fix, start from a fresh ``--runs`` folder.
"""

from __future__ import annotations

import datetime as dt
import hashlib
import json
import os
import platform
import shlex
import subprocess
import sys
from pathlib import Path
from typing import Any

import torch

from jacta_warp.provenance import device_name, versions

REPO = Path(__file__).resolve().parents[2]


def digest(data: Any) -> str:
    """Short stable hash of JSON-able ``data`` (key order does not matter)."""
    text = json.dumps(data, sort_keys=True, default=str)
    return hashlib.sha1(text.encode()).hexdigest()[:10]


def git_commit() -> str:
    """HEAD of the checkout, with ``+dirty`` when tracked files differ from it."""
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True, text=True, check=True)
        dirty = subprocess.run(["git", "status", "--porcelain", "-uno"], cwd=REPO, capture_output=True, text=True)
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")


def now() -> str:
    return dt.datetime.now(dt.UTC).isoformat(timespec="seconds")


def provenance(argv: list[str], device: torch.device) -> dict[str, Any]:
    """What a result file says about where and how it was made (taken when the experiment starts)."""
    return {
        "date": now(),
        "command": shlex.join(["python", "-m", "benchmarks.paper", *argv]),
        "device": str(device),
        "device_name": device_name(device),
        "host": platform.node(),
        "git_commit": git_commit(),
        "versions": versions(),
        "omp_num_threads": os.environ.get("OMP_NUM_THREADS"),
        # 1-minute load average when the experiment began: above the core count, timings were taken under load
        "load_average_at_start": os.getloadavg()[0],
    }


def finished() -> dict[str, Any]:
    """When an experiment's last unit was done, and the load then."""
    return {"finished": now(), "load_average_at_end": os.getloadavg()[0]}


def say(text: str) -> None:
    print(text, flush=True)


def run_logged(command: list[str], log: Path | None, env: dict[str, str] | None = None) -> None:
    """Run a unit's command; its output goes to ``log`` (or this terminal). A failure is an error that
    names the command and where its output is."""
    environment = {**os.environ, "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS", "1"), **(env or {})}
    if log is None:
        result = subprocess.run(command, env=environment)
    else:
        with Path(log).open("w") as f:
            result = subprocess.run(command, env=environment, stdout=f, stderr=subprocess.STDOUT)
    if result.returncode != 0:
        where = f"; its output is in {log}" if log else ""
        raise SystemExit(f"unit failed (exit {result.returncode}): {shlex.join(command)}{where}")


def python_module(module: str) -> list[str]:
    """The command prefix that runs ``module`` with this interpreter."""
    return [sys.executable, "-m", module]
