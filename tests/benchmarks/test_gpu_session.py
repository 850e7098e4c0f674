"""benchmarks/gpu_session.sh in its dry mode: every step of every phase is a program whose arguments its own
parser accepts, so a phase cannot fail on the GPU machine for a reason the CPU could have caught."""

from __future__ import annotations

import importlib.util
import os
import shlex
import shutil
import subprocess
from pathlib import Path

import pytest
from conftest import WITHOUT_SPOT_EXTRA, run_python

from jacta_rl import cli as train_cli
from jacta_warp.cli import plan as plan_cli
from jacta_warp.task import load_task

REPO = Path(__file__).resolve().parents[2]
SCRIPT = REPO / "benchmarks" / "gpu_session.sh"
PHASES = ("check", "robot", "learner", "train", "scale")


def dry_steps(phase: str, out: Path) -> list[tuple[int, list[str]]]:
    """(timeout s, argv) of each step ``PHASE=phase DRY_RUN=1 bash gpu_session.sh`` prints."""
    env = {k: v for k, v in os.environ.items() if k != "OUT"} | {"PHASE": phase, "DRY_RUN": "1", "JACTA_OUT": str(out)}
    done = subprocess.run(["bash", str(SCRIPT)], cwd=REPO, env=env, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    steps = [shlex.split(line) for line in done.stdout.splitlines() if line.startswith("step ")]
    assert steps, f"PHASE={phase} printed no step:\n{done.stdout}{done.stderr}"
    return [(int(seconds), argv) for _, seconds, *argv in steps]


def check_benchmark_scaling(args: list[str]) -> None:
    spec = importlib.util.spec_from_file_location("benchmark_scaling", REPO / "benchmarks" / "benchmark_scaling.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    module.parse_args(args)  # argparse exits 2 on an unknown or malformed option


def check_pytest(args: list[str]) -> None:
    """Collects what the step would run, without the ``spot`` extra (the GPU machine has none)."""
    run = f"import os, pytest\nos.chdir({str(REPO)!r})\nsys.exit(pytest.main({[*args, '--collect-only']!r}))"
    done = run_python(f"{WITHOUT_SPOT_EXTRA}\n{run}")
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-2000:]


def check_plan(args: list[str]) -> None:
    plan_cli.parse_command(args)


def check_train(args: list[str]) -> None:
    load_task(train_cli.parse_command(args).task)


CHECKS = {
    ("benchmarks/benchmark_scaling.py",): check_benchmark_scaling,
    ("-m", "pytest"): check_pytest,
    ("-m", "jacta_warp.cli.plan"): check_plan,
    ("-m", "jacta_rl.cli"): check_train,
}
"""How each python3 command of the script is checked, by the arguments that name the program."""


@pytest.mark.parametrize("phase", PHASES)
def test_every_step_is_a_program_its_parser_accepts(phase: str, tmp_path: Path) -> None:
    for seconds, (program, *args) in dry_steps(phase, tmp_path):
        assert 0 < seconds <= 600, f"{program} {args}: a step must fit one device call"
        assert shutil.which(program), f"step program {program!r} is not an executable (a shell function?)"
        assert program == "python3", f"no check for {program} {args}: add one to this test"
        key = next((key for key in CHECKS if tuple(args[: len(key)]) == key), None)
        assert key is not None, f"no check for python3 {shlex.join(args)}: add one to this test"
        CHECKS[key](args[len(key) :])


def test_an_unknown_phase_is_refused(tmp_path: Path) -> None:
    env = os.environ | {"PHASE": "chek", "DRY_RUN": "1", "JACTA_OUT": str(tmp_path)}
    done = subprocess.run(["bash", str(SCRIPT)], cwd=REPO, env=env, capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and "unknown PHASE=chek" in done.stderr
