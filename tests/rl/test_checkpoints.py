"""Checkpoints hold plain data only (a pickle payload is refused unrun), belong to one version of a task, and
training never writes non-finite weights."""

from __future__ import annotations

import dataclasses
import os
import re
from pathlib import Path

import pytest
import torch
from conftest import cached_task

from jacta_rl.cli import main as train_main
from jacta_rl.networks import Actor
from jacta_rl.policy import load_policy
from jacta_rl.train import TrainConfig, Trainer, checkpoint_config
from jacta_warp.errors import RunFailed

TINY = dict(epochs=1, cycles=2, rollouts=2, updates=4, batch_size=16, eval_episodes=1, device="cpu")


class Payload:
    """Unpickling this runs ``touch <marker>``."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


@pytest.fixture(scope="module")
def trainer(tmp_path_factory: pytest.TempPathFactory) -> Trainer:
    out = tmp_path_factory.mktemp("run")
    trainer = Trainer("box_push", TrainConfig(**TINY), out)
    trainer.train(progress_bar=False)
    return trainer


def test_a_pickle_payload_is_refused_without_running(trainer: Trainer, tmp_path: Path) -> None:
    marker, crafted = tmp_path / "payload_ran", tmp_path / "checkpoint.pt"
    torch.save({"version": 2, "actor": Payload(marker)}, crafted)
    with pytest.raises(ValueError, match=r"holds more than tensors and plain data, so it was not unpickled"):
        load_policy(crafted)
    with pytest.raises(ValueError, match=r"cannot read checkpoint .*not unpickled"):
        trainer.load(crafted)
    assert not marker.exists()


def test_a_checkpoint_of_other_task_files_is_refused(trainer: Trainer, tmp_path: Path) -> None:
    other = Trainer(dataclasses.replace(cached_task("box_push"), digest="0" * 64), TrainConfig(**TINY), tmp_path)
    with pytest.raises(ValueError, match=r"was trained with other task files than those of 'box_push'"):
        other.load(trainer.out / "checkpoint.pt")
    assert load_policy(trainer.out).metadata["task_digest"] == cached_task("box_push").digest


def test_a_non_finite_weight_stops_training_and_keeps_the_last_good_checkpoint(tmp_path: Path) -> None:
    trainer = Trainer("box_push", TrainConfig(**{**TINY, "epochs": 2}), tmp_path)
    trainer.config = dataclasses.replace(trainer.config, epochs=1)
    trainer.train(progress_bar=False)
    trainer.config = dataclasses.replace(trainer.config, epochs=2)
    with torch.no_grad():
        next(trainer.critic.parameters()).view(-1)[0] = float("nan")
    with pytest.raises(RunFailed, match=r"training diverged in epoch 2: a non-finite loss .* keeps epoch 1"):
        trainer.train(progress_bar=False)
    saved = torch.load(tmp_path / "checkpoint.pt", weights_only=True)
    assert saved["epoch"] == 1
    assert all(v.isfinite().all() for v in saved["critic"].values() if v.is_floating_point())


@pytest.mark.parametrize("part", ["critic", "actor"])
def test_a_checkpoint_with_a_non_finite_weight_is_refused_on_resume(
    trainer: Trainer, tmp_path: Path, part: str
) -> None:
    """A hand-edited or damaged checkpoint (here a NaN normaliser statistic or weight) is refused when read,
    rather than resumed until the first update calls it a divergence."""
    state = torch.load(trainer.out / "checkpoint.pt", weights_only=True)
    key = next(k for k, v in state[part].items() if v.is_floating_point())
    state[part][key] = torch.full_like(state[part][key], float("nan"))
    edited = tmp_path / "checkpoint.pt"
    torch.save(state, edited)
    fresh = Trainer("box_push", TrainConfig(**TINY), tmp_path / "resumed")
    with pytest.raises(ValueError, match=re.escape(f"checkpoint.pt: non-finite {part} weights ({key})")):
        fresh.load(edited)


def test_jacta_train_exits_1_when_training_diverges(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    args = [f"{k}={v}" for k, v in TINY.items()]
    code = train_main(["task=box_push", *args, "actor_lr=1e30", "critic_lr=1e30", "quiet=true", f"out={tmp_path}"])
    assert code == 1
    assert "jacta-train: failed: training diverged in epoch 1" in capsys.readouterr().err
    assert not (tmp_path / "checkpoint.pt").exists()


def test_a_checkpoint_is_read_with_the_activation_it_trained(trainer: Trainer, tmp_path: Path) -> None:
    """Version 3 carries ``activation``; version 2 predates it and its networks were tanh. The weights of one
    fit the other network, so reading them with the wrong activation would change the policy without a word."""
    state = torch.load(trainer.out / "checkpoint.pt", weights_only=True)
    assert state["version"] == 3 and state["config"]["activation"] == "tanh"
    old, relu_file = tmp_path / "v2.pt", tmp_path / "relu.pt"
    torch.save({**state, "version": 2, "config": {k: v for k, v in state["config"].items() if k != "activation"}}, old)
    torch.save({**state, "config": {**state["config"], "activation": "relu"}}, relu_file)
    assert checkpoint_config(old)["activation"] == "tanh"  # what a resume through jacta-train builds
    assert checkpoint_config(relu_file)["activation"] == "relu"
    observation = torch.randn(5, trainer.task.nq + trainer.task.nv)
    goal = torch.randn_like(observation)
    weights = {k.removeprefix("module."): v for k, v in state["actor"].items()}
    readings = {}
    for name in ("tanh", "relu"):
        actor = Actor(observation.shape[-1], trainer.task.nu, activation=name)
        actor.load_state_dict(weights)
        readings[name] = actor(observation, goal)
    torch.testing.assert_close(load_policy(old).actor(observation, goal), readings["tanh"])
    torch.testing.assert_close(load_policy(relu_file).actor(observation, goal), readings["relu"])
    assert not torch.allclose(readings["relu"], readings["tanh"]), "the two readings differ"
    with pytest.raises(ValueError, match=r"was trained with activation=tanh, not relu"):
        Trainer("box_push", TrainConfig(**TINY, activation="relu"), tmp_path / "relu_run").load(old)
    with pytest.raises(ValueError, match=r"was trained with activation=relu, not tanh"):
        trainer.load(relu_file)
    Trainer("box_push", TrainConfig(**TINY), tmp_path / "resumed").load(old)


def test_a_checkpoint_of_an_unknown_activation_is_refused_naming_the_file(trainer: Trainer, tmp_path: Path) -> None:
    state = torch.load(trainer.out / "checkpoint.pt", weights_only=True)
    edited = tmp_path / "checkpoint.pt"
    torch.save({**state, "config": {**state["config"], "activation": "gelu"}}, edited)
    message = re.escape(f"{edited}: its config's activation 'gelu' is not one of relu, tanh")
    for read in (load_policy, Trainer("box_push", TrainConfig(**TINY), tmp_path / "run").load):
        with pytest.raises(ValueError, match=message):
            read(edited)
