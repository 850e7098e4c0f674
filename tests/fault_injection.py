"""Run a command in a child process that sends itself a signal at a chosen point (the interruption tests).

    python tests/fault_injection.py <point> <SIGINT|SIGTERM|SIGKILL> <module> [key=value ...]

Points (``N`` counts from 1):
    setup          when a search is built (``Search._setup``), before any tick
    tick=N         right after the search's N-th tick in this process
    swap=NAME:N    the N-th replacement of an existing folder NAME, after the old folder is moved aside
                   and before the new one is renamed in (``os.replace(NAME.tmp, NAME)``)
    write=NAME     just before file NAME (e.g. summary.json) is renamed into place
    saved=N        right after the trainer's N-th checkpoint, before that epoch's metrics
    update=N       at the trainer's N-th ``update`` (mid-epoch)

The signal goes through the real handlers (SIGINT, SIGTERM), kills the process at once (SIGKILL) or
stops it until SIGCONT (SIGSTOP).
"""

from __future__ import annotations

import os
import runpy
import signal
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _command(point: str, sig: str, module: str, args: list[str]) -> tuple[list[str], dict]:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"}
    return [sys.executable, str(Path(__file__)), point, sig, module, *args], env


def run(point: str, sig: str, module: str, args: list[str], timeout: float = 300) -> subprocess.CompletedProcess:
    """This script in a child process (this checkout's packages, one thread); its result."""
    command, env = _command(point, sig, module, args)
    return subprocess.run(command, capture_output=True, text=True, timeout=timeout, env=env)


def start(point: str, sig: str, module: str, args: list[str]) -> subprocess.Popen:
    """``run`` without waiting (output piped, text)."""
    command, env = _command(point, sig, module, args)
    return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


def _fire(sig: signal.Signals) -> None:
    sys.stdout.flush()
    sys.stderr.flush()
    os.kill(os.getpid(), sig)


def _counting(function, n: int, sig: signal.Signals, *, before: bool = False):
    calls = 0

    def wrapped(*args, **kwargs):
        nonlocal calls
        calls += 1
        if before and calls == n:
            _fire(sig)
        result = function(*args, **kwargs)
        if not before and calls == n:
            _fire(sig)
        return result

    return wrapped


def install(point: str, sig: signal.Signals) -> None:
    """Patch the code of ``point`` (see the module docstring) to send ``sig``."""
    name, _, value = point.partition("=")
    if name in ("setup", "tick"):
        from jacta_warp.planner.search import Search

        if name == "setup":
            Search._setup = _counting(Search._setup, 1, sig, before=True)
        else:
            Search.tick = _counting(Search.tick, int(value), sig)
    elif name in ("swap", "write"):
        folder, _, count = value.partition(":")
        target, remaining = folder, int(count or 1)
        replace = os.replace

        def patched(src, dst, *args, **kwargs):
            nonlocal remaining
            src, dst = Path(src), Path(dst)
            hit = dst.name == target and src.name == target + ".tmp"
            if name == "swap":
                hit = hit and dst.with_name(target + ".old").exists()
            if hit:
                remaining -= 1
                if remaining == 0:
                    _fire(sig)
            return replace(src, dst, *args, **kwargs)

        os.replace = patched
    elif name in ("saved", "update"):
        from jacta_rl.train import Trainer

        if name == "saved":
            Trainer.save = _counting(Trainer.save, int(value), sig)
        else:
            Trainer.update = _counting(Trainer.update, int(value), sig, before=True)
    else:
        raise SystemExit(f"unknown fault point {point!r}")


if __name__ == "__main__":
    signal.signal(signal.SIGINT, signal.default_int_handler)  # as a terminal starts it, also from a background job
    point, sig, module, *argv = sys.argv[1:]
    install(point, signal.Signals[sig])
    sys.argv = [module, *argv]
    runpy.run_module(module, run_name="__main__", alter_sys=True)
