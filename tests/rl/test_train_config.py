"""TrainConfig: every number has a declared range; epochs=0 is honoured, never read as "the default"."""

from __future__ import annotations

import dataclasses
import typing
from pathlib import Path

import pytest

from jacta_rl.train import TrainConfig, Trainer
from jacta_warp.config import ConfigError, field_bounds, parse


def test_every_numeric_key_declares_its_range() -> None:
    hints = typing.get_type_hints(TrainConfig)
    numeric = [f.name for f in dataclasses.fields(TrainConfig) if hints[f.name] in (int, float, int | None)]
    assert len(numeric) >= 18
    assert [name for name in numeric if field_bounds(TrainConfig, name) is None] == []


@pytest.mark.parametrize(
    ("key", "value", "match"),
    [
        ("gamma", 1.0, r"gamma: must be in \[0, 1\), got 1.0"),
        ("gamma", 1.5, r"gamma: must be in \[0, 1\)"),
        ("updates", 0, r"updates: must be >= 1, got 0"),
        ("batch_size", 0, r"batch_size: must be >= 1"),
        ("cycles", 0, r"cycles: must be >= 1"),
        ("rollouts", 0, r"rollouts: must be >= 1"),
        ("epochs", -1, r"epochs: must be >= 0"),
        ("tau", 0.0, r"tau: must be in \(0, 1\]"),
        ("actor_lr", -1.0, r"actor_lr: must be > 0"),
        ("critic_lr", float("nan"), r"critic_lr: expected a finite number"),
        ("her_fraction", 2.0, r"her_fraction: must be in \[0, 1\]"),
        ("eval_episodes", 0, r"eval_episodes: must be >= 1"),
        ("buffer_size", 0, r"buffer_size: must be >= 1"),
        ("imitation_steps", -1, r"imitation_steps: must be >= 0"),
        ("absorbing_success", 1, r"absorbing_success: expected true or false"),
        # 2**64 - 1 failed in the evaluation env (seed + 1) and 2**64 inside torch ("Overflow when unpacking long long")
        ("seed", 2**63, r"seed: must be in \[0, 9223372036854775808\), got 9223372036854775808"),
        ("seed", 2**64, r"seed: must be in \[0, 9223372036854775808\)"),
    ],
)
def test_out_of_range_values_are_refused_at_parse_time(key: str, value: object, match: str) -> None:
    with pytest.raises(ConfigError, match=r"train\.yaml: " + match):
        parse(TrainConfig, {key: value}, "train.yaml")


def test_zero_epochs_trains_nothing(tmp_path: Path) -> None:
    config = TrainConfig(epochs=0, cycles=1, rollouts=2, updates=1, batch_size=8, eval_episodes=1, device="cpu")
    trainer = Trainer("box_push", config, tmp_path)
    assert trainer.train(progress_bar=False) == [] and trainer.epoch == 0
