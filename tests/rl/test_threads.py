"""Torch threads: one on the CPU by default (the fast setting next to the simulator), recorded in every metrics row."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from jacta_rl.threads import resolve_torch_threads, set_torch_threads


@pytest.fixture
def restore_threads():
    before = torch.get_num_threads()
    yield
    torch.set_num_threads(before)


def test_automatic_threads_are_one_on_the_cpu_and_torchs_on_cuda(restore_threads) -> None:
    assert resolve_torch_threads(0, "cpu") == 1
    assert resolve_torch_threads(3, "cpu") == 3
    torch.set_num_threads(2)
    assert resolve_torch_threads(0, "cuda") == 2
    with pytest.raises(ValueError, match="torch_threads must be >= 0"):
        resolve_torch_threads(-1, "cpu")
    assert set_torch_threads(0, "cpu") == 1 == torch.get_num_threads()


def test_the_trainer_sets_and_records_its_threads(tmp_path: Path, restore_threads) -> None:
    from jacta_rl.train import TrainConfig, Trainer, run_summary

    torch.set_num_threads(2)
    config = TrainConfig(epochs=1, cycles=1, rollouts=1, updates=1, batch_size=8, eval_episodes=1, device="cpu")
    trainer = Trainer("box_push", config, tmp_path)
    assert torch.get_num_threads() == 1 and trainer.torch_threads == 1
    trainer.train(progress_bar=False)
    assert trainer.history[-1]["torch_threads"] == 1 and run_summary(trainer)["torch_threads"] == 1
    Trainer("box_push", TrainConfig(**{**config.__dict__, "torch_threads": 2}), tmp_path / "b")
    assert torch.get_num_threads() == 2
