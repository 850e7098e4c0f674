"""The replay-buffer transforms in a stock TorchRL buffer: the storage holds the same transition keys from every
source, the planner's padded layout is refused, the executed action is stored."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from conftest import box_push_demos
from tensordict.nn import TensorDictModule
from torchrl.collectors import Collector
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from torchrl.envs import StepCounter, TransformedEnv

from jacta_rl.buffers import TRANSITION_KEYS, load_demo_transitions
from jacta_rl.collectors import PlannerCollector
from jacta_rl.env import JactaEnv
from jacta_rl.networks import RunningNormalizer
from jacta_rl.transforms import replay_transform
from jacta_warp.planner.demos import load_demos, save_demos

STORED = {*TRANSITION_KEYS, ("next", "absorbing"), "index"}
"""What the buffer holds: the transition keys, the absorbing flag and TorchRL's sample index."""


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


def test_collector_and_planner_batches_fill_one_storage_with_the_same_keys() -> None:
    # a Collector over TransformedEnv(JactaEnv, StepCounter()) carries step_count, PlannerCollector batches do not:
    # the demo rows of one LazyTensorStorage then held uninitialised memory there (step_count 4.6e18), unsaid
    task, demos = box_push_demos()
    env = JactaEnv(task, num_envs=2, device="cpu")
    online = first_batch(TransformedEnv(env, StepCounter()))
    assert "step_count" in online.keys()
    demo = next(iter(PlannerCollector(demos, task.horizon, episodes_per_batch=2)))
    buffer = stock_buffer(env)
    buffer.extend(online.reshape(-1))
    buffer.extend(demo.reshape(-1))
    stored = buffer[:]
    assert set(stored.keys(True, True)) == STORED
    assert all(value.isfinite().all() for value in stored.values(True, True) if value.is_floating_point())


def test_raw_load_demos_rows_are_refused_and_load_demo_transitions_go_in(tmp_path: Path) -> None:
    # load_demos rows have no ("next", "goal") (uninitialised memory, -3.9e17, beside Collector rows) and padding
    task, demos = box_push_demos()
    save_demos(demos, tmp_path / "demos", task)
    env = JactaEnv(task, num_envs=2, device="cpu")
    buffer = stock_buffer(env)
    buffer.extend(first_batch(env).reshape(-1))
    with pytest.raises(ValueError, match=r"planner's demonstration layout .*load_demo_transitions\(folder\)"):
        buffer.extend(load_demos(tmp_path / "demos", task).reshape(-1))
    transitions = load_demo_transitions(tmp_path / "demos", task)
    buffer.extend(transitions)
    assert len(buffer) == 2 * task.horizon + int(demos["mask"].sum()), "the real demo steps only"
    torch.testing.assert_close(buffer[2 * task.horizon :]["next", "goal"], transitions["next", "goal"])
    with pytest.raises(KeyError, match=r"lacks the transition keys \[\('next', 'goal'\)\]"):
        buffer.extend(transitions.exclude(("next", "goal")))


def test_the_buffer_stores_the_executed_action_and_the_batch_keeps_the_policys() -> None:
    env = JactaEnv("box_push_friction", num_envs=2, device="cpu")
    push = TensorDictModule(lambda obs: torch.full((*obs.shape[:-1], 1), 5.0), ["observation"], ["action"])
    with pytest.warns(UserWarning, match="executed clamped"):
        batch = first_batch(env, push)
    buffer = stock_buffer(env)
    buffer.extend(batch.reshape(-1))
    assert (batch["action"] == 5.0).all(), "the rollout keeps the policy's action"
    assert (buffer[:]["action"] == 1.0).all() and buffer[:]["action"].dtype == torch.float32
