"""Fixtures of the deployment tests: an untrained spot_box_grasp checkpoint in jacta-train's format and a
fake Spot served over real gRPC (TLS) on 127.0.0.1 (jacta_rl.deploy.testing)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from jacta_rl.deploy.cli import deploy
from jacta_rl.train import TrainConfig, Trainer

from .fake_robot import TASK, robot_args, start_fake


@pytest.fixture(scope="session")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """An untrained spot_box_grasp policy saved by Trainer.save (the checkpoint format under test)."""
    out = tmp_path_factory.mktemp("run")
    trainer = Trainer(TASK, TrainConfig(epochs=1, device="cpu", rollouts=1, eval_episodes=1), out)
    trainer.save(out / "checkpoint.pt")
    return out


@pytest.fixture
def credentials(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("BOSDYN_CLIENT_USERNAME", "user")
    monkeypatch.setenv("BOSDYN_CLIENT_PASSWORD", "password")


@pytest.fixture
def fake(tmp_path: Path, credentials: None):
    robot = start_fake(tmp_path / "certs")
    yield robot
    robot.shutdown()


@pytest.fixture
def execute(run_dir: Path) -> Callable[..., dict]:
    """``execute(robot, out, *extra)``: a short run against the fake robot; returns its summary."""

    def run(robot, out: Path, *extra: str) -> dict:
        return deploy(robot_args(run_dir, robot, out, *extra))

    return run
