"""The replay-buffer transforms in a stock TorchRL buffer: the executed action is stored."""

from __future__ import annotations

import pytest
import torch
from tensordict.nn import TensorDictModule
from torchrl.collectors import Collector
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from jacta_rl.env import JactaEnv
from jacta_rl.networks import RunningNormalizer
from jacta_rl.transforms import replay_transform


def stock_buffer(env: JactaEnv) -> TensorDictReplayBuffer:
    normalizer = RunningNormalizer(env.task.nq + env.task.nv, groups=2)
    return TensorDictReplayBuffer(storage=LazyTensorStorage(10_000), transform=replay_transform(normalizer))


def first_batch(env, policy=None, horizon: int = 75):
    frames = env.batch_size.numel() * horizon  # whole episodes (box_push_friction: horizon 75)
    collector = Collector(env, policy, frames_per_batch=frames, total_frames=-1, auto_register_policy_transforms=False)
    try:
        return next(iter(collector))
    finally:
        collector.shutdown()


def test_the_buffer_stores_the_executed_action_and_the_batch_keeps_the_policys() -> None:
    env = JactaEnv("box_push_friction", num_envs=2, device="cpu")
    push = TensorDictModule(lambda obs: torch.full((*obs.shape[:-1], 1), 5.0), ["observation"], ["action"])
    with pytest.warns(UserWarning, match="executed clamped"):
        batch = first_batch(env, push)
    buffer = stock_buffer(env)
    buffer.extend(batch.reshape(-1))
    assert (batch["action"] == 5.0).all(), "the rollout keeps the policy's action"
    assert (buffer[:]["action"] == 1.0).all() and buffer[:]["action"].dtype == torch.float32
