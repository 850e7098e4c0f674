"""Where the envs run beside the learner: ``env_device`` (a handful of worlds on the CPU beside a CUDA learner)."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from jacta_rl.train import CPU_ENV_LIMIT, TrainConfig, Trainer, resolve_env_device

TINY = dict(epochs=1, cycles=2, rollouts=2, updates=4, batch_size=32, eval_episodes=2)


def test_auto_keeps_a_handful_of_worlds_on_the_cpu_beside_a_cuda_learner() -> None:
    cpu, cuda = torch.device("cpu"), torch.device("cuda", 0)
    assert resolve_env_device("auto", cpu, 2) == cpu
    assert resolve_env_device("auto", cuda, 2) == cpu
    assert resolve_env_device("auto", cuda, CPU_ENV_LIMIT) == cpu
    assert resolve_env_device("auto", cuda, CPU_ENV_LIMIT + 1) == cuda
    assert resolve_env_device("cpu", cuda, 4096) == cpu
    with pytest.raises(ValueError, match=r"env_device: device='gpu' is not a device"):
        resolve_env_device("gpu", cpu, 2)


def test_a_cpu_learner_acts_with_its_own_policy(tmp_path: Path) -> None:
    trainer = Trainer("box_push", TrainConfig(**TINY, device="cpu"), tmp_path)
    assert trainer.env_device == torch.device("cpu") and trainer.env_acting is trainer.acting


@pytest.mark.gpu
def test_a_cuda_learner_collects_on_the_cpu_with_the_learners_weights(tmp_path: Path) -> None:
    trainer = Trainer("box_push", TrainConfig(**TINY, device="cuda"), tmp_path)
    assert trainer.env.sim.backend == "mujoco" and trainer.env_acting is not trainer.acting
    trainer.train(progress_bar=False)
    trainer.sync_env_policy()
    for (key, live), copy in zip(
        trainer.acting.state_dict().items(), trainer.env_acting.state_dict().values(), strict=True
    ):
        assert copy.device.type == "cpu" and torch.equal(copy, live.cpu()), key
    assert trainer.buffer.storage[: len(trainer.buffer)]["observation"].device.type == "cuda"
