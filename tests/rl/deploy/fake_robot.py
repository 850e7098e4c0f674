"""Helpers of the deployment tests: the fake Spot of jacta_rl.deploy.testing posed for spot_box_grasp, and short
runs of the command against it. The fake needs the ``spot`` extra; without it the tests that use it skip."""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING

import pytest

from jacta_rl.deploy.cli import deploy
from jacta_warp.task import load_task

if TYPE_CHECKING:
    from jacta_rl.deploy.testing import FakeSpot

SPOT_EXTRA = "the fake Spot needs the spot extra (bosdyn-client): pip install 'jacta-warp[spot]'"

TASK = "spot_box_grasp"
FAST = ["--gain-ramp-s", "0.2", "--actions", "2"]
"""Short runs: 0.2 s gain ramp, two 0.4 s actions, 0.4 s final hold."""
UNHURRIED = ["--state-timeout-s", "1.0", "--command-horizon-s", "1.0"]
"""For runs whose stop under test is not a stale state or a stalled loop: a scheduling hiccup of the
2-core CI machine (joint state 106 ms old once) must not stop them first (those watchdogs have their own tests)."""


def start_fake(cert_dir: Path, **kwargs) -> FakeSpot:
    """A fake Spot whose arm rests at the task's start pose (so the move phase is short); skips the calling test
    where the ``spot`` extra is not installed."""
    pytest.importorskip("bosdyn.client", reason=SPOT_EXTRA)
    from jacta_rl.deploy.testing import STAND, FakeSpot

    robot = FakeSpot(cert_dir, **kwargs).start()
    pose = STAND.copy()
    pose[12:19] = load_task(TASK).start_qpos.numpy()[:7]
    robot.set_pose(pose)
    return robot


def robot_args(run_dir: Path, robot: FakeSpot, out: Path, *extra: str) -> list[str]:
    """Command line of a short --execute run against ``robot`` writing its report to ``out``."""
    args = ["--checkpoint", str(run_dir), "--hostname", "127.0.0.1", "--port", str(robot.port)]
    return [*args, "--robot-cert", str(robot.ca_path), "--execute", "--out", str(out), *FAST, *extra]


def execute_in_thread(run_dir: Path, robot: FakeSpot, out: Path, *extra: str) -> tuple[threading.Thread, dict]:
    """A 20-action run in a thread (for faults injected while it runs); the summary lands in the dict."""
    result: dict = {}

    def target() -> None:
        result["summary"] = deploy(robot_args(run_dir, robot, out, "--actions", "20", *extra))

    thread = threading.Thread(target=target)
    thread.start()
    return thread, result


def wait_for_messages(robot: FakeSpot, count: int, timeout: float = 20.0) -> None:
    deadline = time.time() + timeout
    while len(robot.state.messages) < count:
        assert time.time() < deadline, f"fewer than {count} stream messages arrived"
        time.sleep(0.01)
