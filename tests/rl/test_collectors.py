"""PlannerCollector yields demo episodes in the layout of JactaEnv rollouts and fills TorchRL buffers."""

from __future__ import annotations

import torch
from conftest import cached_task
from torchrl.data import LazyTensorStorage, ReplayBuffer

from jacta_rl.buffers import TRANSITION_KEYS
from jacta_rl.collectors import PlannerCollector
from jacta_rl.env import JactaEnv
from jacta_warp.cli.plan import demo_targets
from jacta_warp.planner.config import load_planner_config
from jacta_warp.planner.demos import extract_demos
from jacta_warp.planner.search import Search


def box_push_demos():
    task = cached_task("box_push_friction")
    search = Search(
        task,
        load_planner_config({"device": "cpu", "n_trees": 2, "batch_per_tree": 4, "capacity": 300, "max_nodes": 300}),
    )
    search.run(progress_bar=False)
    demos, _ = extract_demos(task, search.tree, demo_targets(search), task.spec.success_threshold)
    return task, demos


def test_planner_collector_matches_env_rollouts_and_fills_a_buffer() -> None:
    task, demos = box_push_demos()
    collector = PlannerCollector(demos, task.horizon, episodes_per_batch=3, total_batches=2, seed=1)
    batches = list(collector)
    assert len(batches) == 2 and len(collector) == 2
    env = JactaEnv(task, num_envs=3, device="cpu")
    online = env.rollout(task.horizon, break_when_any_done=False).select(*TRANSITION_KEYS)
    for batch in batches:
        assert batch.batch_size == online.batch_size
        for key in TRANSITION_KEYS:
            assert batch[key].shape == online[key].shape and batch[key].dtype == online[key].dtype, key
    assert batches[0]["next", "reward"].max() == 0.0, "demonstrations reach the goal"
    buffer = ReplayBuffer(storage=LazyTensorStorage(10_000), batch_size=32)
    buffer.extend(online.reshape(-1))
    buffer.extend(batches[0].reshape(-1))
    assert len(buffer) == 6 * task.horizon
    sample = buffer.sample()
    assert set(sample.keys(True, True)) >= set(TRANSITION_KEYS)


def test_planner_collector_state_dict_reproduces_the_stream() -> None:
    task, demos = box_push_demos()
    a = PlannerCollector(demos, task.horizon, episodes_per_batch=2, seed=5)
    it = iter(a)
    next(it)
    state = a.state_dict()
    expected = next(it)
    b = PlannerCollector(demos, task.horizon, episodes_per_batch=2, seed=0)
    b.load_state_dict(state)
    torch.testing.assert_close(next(iter(b))["observation"], expected["observation"])


def test_mixing_collector_with_torchrl_collector_follows_the_schedule() -> None:
    from torchrl.collectors import Collector

    from jacta_rl.buffers import DemoSchedule
    from jacta_rl.collectors import MixingCollector

    task, demos = box_push_demos()
    env = JactaEnv(task, num_envs=4, device="cpu")
    online = Collector(env, None, frames_per_batch=4 * task.horizon, total_frames=-1)
    planner = PlannerCollector(demos, task.horizon, episodes_per_batch=4)
    mixer = MixingCollector(online, planner, DemoSchedule("fixed", 0.5), 4, task.horizon, total_batches=3)
    batches = list(mixer)
    assert len(batches) == 3
    for batch in batches:
        assert batch.batch_size == torch.Size([4, task.horizon])
        assert set(batch.keys(True, True)) == set(TRANSITION_KEYS)
        assert (batch["next", "reward"][:2].amax(dim=(1, 2)) == 0.0).all(), "two demonstrations first"
    initial = MixingCollector(online, planner, DemoSchedule("initial"), 4, task.horizon, total_batches=1)
    initial.set_progress(epoch=1, success_rate=0.0)
    next(iter(initial))
    assert initial.last_demo_count == 0
    mixer.shutdown()
