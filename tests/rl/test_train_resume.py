"""jacta-train interrupted and resumed: the checkpoint comes before the metrics row, Ctrl-C keeps the last
checkpoint, and a resumed run continues exactly as the uninterrupted one (replay buffer, collector state and
every random generator restored)."""

from __future__ import annotations

import csv
import os
import signal
from pathlib import Path

import fault_injection
import pytest
import torch
from conftest import box_push_demos

from jacta_rl.cli import TRAIN_RUN, main
from jacta_rl.train import TrainConfig, Trainer
from jacta_warp.planner.demos import save_demos
from jacta_warp.run_folder import folder_state

TINY = dict(epochs=2, cycles=3, rollouts=2, updates=10, batch_size=64, eval_episodes=2, device="cpu")
ARGS = ["task=box_push_friction", "quiet=true", *(f"{k}={v}" for k, v in TINY.items())]
TRAIN = "jacta_rl.cli"


def rows(run: Path) -> list[dict]:
    """metrics.csv without the seconds column (wall time differs between runs)."""
    with (run / "metrics.csv").open() as f:
        return [{k: v for k, v in row.items() if k != "seconds"} for row in csv.DictReader(f)]


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("train") / "uninterrupted"
    assert main([*ARGS, f"out={out}"]) == 0
    return out


@pytest.mark.parametrize("update_mode", ["fused", "eager"])
def test_a_resumed_trainer_continues_exactly_as_the_uninterrupted_one(tmp_path: Path, update_mode: str) -> None:
    task, demos = box_push_demos()
    save_demos(demos, tmp_path / "demos", task)
    # every source of randomness in use: sampled goals (env generators), HER (the trainer's), demos (the collector's)
    config = dict(TINY, goal_bias=0.5, her_fraction=0.5, demos=str(tmp_path / "demos"), demo_ratio=0.5)
    config["update_mode"] = update_mode
    straight = Trainer("box_push_friction", TrainConfig(**config), tmp_path / "straight")
    straight.train(progress_bar=False)
    first = Trainer("box_push_friction", TrainConfig(**{**config, "epochs": 1}), tmp_path / "first")
    first.train(progress_bar=False)
    torch.manual_seed(1234)  # the resumed process starts from other random states
    resumed = Trainer("box_push_friction", TrainConfig(**config), tmp_path / "resumed")
    resumed.load(tmp_path / "first" / "checkpoint.pt")
    resumed.train(progress_bar=False)
    strip = [{k: v for k, v in row.items() if k != "seconds"} for row in straight.history]
    assert [{k: v for k, v in row.items() if k != "seconds"} for row in resumed.history] == strip
    for (key, a), b in zip(straight.loss.state_dict().items(), resumed.loss.state_dict().values(), strict=True):
        assert torch.equal(a, b), key
    for name, generator in straight._generators().items():
        assert torch.equal(generator.get_state(), resumed._generators()[name].get_state()), name
    assert torch.equal(straight.buffer[:]["observation"], resumed.buffer[:]["observation"])


def test_a_kill_after_the_checkpoint_loses_no_metrics_row(tmp_path: Path, uninterrupted) -> None:
    out = tmp_path / "run"
    done = fault_injection.run("saved=1", "SIGKILL", TRAIN, [*ARGS, f"out={out}"])
    assert done.returncode == -9
    assert torch.load(out / "checkpoint.pt", weights_only=False)["epoch"] == 1
    assert not (out / "metrics.csv").exists(), "killed between the checkpoint and its metrics row"
    assert main(["task=box_push_friction", "quiet=true", f"resume={out}"]) == 0
    assert rows(out) == rows(uninterrupted) and len(rows(out)) == 2
    assert folder_state(out, TRAIN_RUN) == "finished"


def test_ctrl_c_keeps_the_last_checkpoint_and_says_how_to_continue(
    tmp_path: Path, uninterrupted, monkeypatch, capsys, ctrl_c
) -> None:
    out, update, calls = tmp_path / "run", Trainer.update, []

    def update_or_interrupt(trainer: Trainer) -> dict:
        calls.append(1)
        if len(calls) == 5:  # epoch 2 of 2
            os.kill(os.getpid(), signal.SIGINT)
        return update(trainer)

    monkeypatch.setattr(Trainer, "update", update_or_interrupt)
    assert main([*ARGS, f"out={out}"]) == 130
    assert capsys.readouterr().err.strip().splitlines()[-1] == (
        f"jacta-train: interrupted in epoch 2; checkpoint of epoch 1 in {out / 'checkpoint.pt'}; "
        f"continue with: jacta-train task=box_push_friction resume={out}"
    )
    assert not list(out.glob("*.tmp")) and not (out / "summary.json").exists()
    assert folder_state(out, TRAIN_RUN) == "unfinished"
    monkeypatch.undo()
    assert main(["task=box_push_friction", "quiet=true", f"resume={out}"]) == 0
    assert rows(out) == rows(uninterrupted)
