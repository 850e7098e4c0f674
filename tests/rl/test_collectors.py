"""PlannerCollector yields demo episodes in the layout of JactaEnv rollouts and fills TorchRL buffers."""

from __future__ import annotations

import pytest
import torch
from conftest import box_push_demos
from torchrl.data import LazyTensorStorage, ReplayBuffer

from jacta_rl.buffers import TRANSITION_KEYS
from jacta_rl.collectors import TRAJ_IDS, PlannerCollector
from jacta_rl.env import JactaEnv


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
        assert set(batch.keys(True, True)) == {*TRANSITION_KEYS, TRAJ_IDS}
        assert (batch["next", "reward"][:2].amax(dim=(1, 2)) == 0.0).all(), "two demonstrations first"
    initial = MixingCollector(online, planner, DemoSchedule("initial"), 4, task.horizon, total_batches=1)
    initial.set_progress(epoch=1, success_rate=0.0)
    next(iter(initial))
    assert initial.last_demo_count == 0
    mixer.shutdown()


class RecordingSource:
    """Online source of env rollouts [k, horizon] that keeps what it yielded and what was asked of it."""

    def __init__(self, task, episodes_per_batch: int):
        self.env = JactaEnv(task, num_envs=episodes_per_batch, device="cpu")
        self.task, self.yielded, self.calls = task, [], []

    def __iter__(self):
        while True:
            batch = self.env.rollout(self.task.horizon, break_when_any_done=False).select(*TRANSITION_KEYS)
            self.yielded.append(batch)
            yield batch

    def set_seed(self, seed: int, static_seed: bool = False) -> int:
        self.calls.append(("set_seed", seed))
        return seed + 1

    def update_policy_weights_(self, *args, **kwargs) -> None:
        self.calls.append(("update_policy_weights_", args))


def mixer_of(task, demos, source, ratio: float, episodes: int, **kwargs):
    from jacta_rl.buffers import DemoSchedule
    from jacta_rl.collectors import MixingCollector

    planner = PlannerCollector(demos, task.horizon, episodes_per_batch=episodes)
    return MixingCollector(source, planner, DemoSchedule("fixed", ratio), episodes, task.horizon, **kwargs)


def test_mixing_collector_serves_every_simulated_episode_and_counts_its_steps() -> None:
    task, demos = box_push_demos()
    source = RecordingSource(task, episodes_per_batch=4)
    mixer = mixer_of(task, demos, source, 0.5, 4, total_batches=3)
    batches = list(mixer)
    served = torch.cat([batch[2:] for batch in batches])  # 2 demos, then 2 online episodes per batch
    simulated = torch.cat(source.yielded)
    assert len(source.yielded) == 2, "the second draw of 4 episodes serves batches 3 and 4"
    assert mixer.online_frames == simulated.numel() == 8 * task.horizon
    assert mixer.demo_frames == 6 * task.horizon and mixer.waiting_episodes == 2
    torch.testing.assert_close(served["observation"], simulated[:6]["observation"])
    torch.testing.assert_close(served["next", "observation"], simulated[:6]["next", "observation"])


def test_mixing_collector_fills_every_batch_from_short_online_batches() -> None:
    task, demos = box_push_demos()
    mixer = mixer_of(task, demos, RecordingSource(task, episodes_per_batch=1), 0.25, 4, total_batches=2)
    batches = list(mixer)
    assert [batch.batch_size for batch in batches] == [torch.Size([4, task.horizon])] * 2
    assert mixer.online_frames == sum(4 - n for n in (1, 1)) * task.horizon

    def cut_episodes():
        while True:
            yield RecordingSource(task, 2).env.rollout(5, break_when_any_done=False)

    with pytest.raises(ValueError, match=r"whole episodes \[\.\.\., horizon=75\], got batch size \(2, 5\)"):
        next(iter(mixer_of(task, demos, cut_episodes(), 0.25, 4)))


def test_mixing_collector_takes_a_collector_over_batched_envs() -> None:
    # TorchRL's Collector over a SerialEnv / ParallelEnv of JactaEnvs yields [workers, N, horizon]: was refused as
    # not "[k, horizon]"
    from torchrl.collectors import Collector
    from torchrl.envs import SerialEnv

    task, demos = box_push_demos()
    env = SerialEnv(2, lambda: JactaEnv(task, 1, "cpu"))
    online = Collector(env, None, frames_per_batch=2 * task.horizon, total_frames=-1)
    try:
        assert next(iter(online)).batch_size == torch.Size([2, 1, task.horizon])
        batches = list(mixer_of(task, demos, online, 0.5, 4, total_batches=2))
    finally:
        online.shutdown()
    assert [batch.batch_size for batch in batches] == [torch.Size([4, task.horizon])] * 2
    assert (batches[1]["next", "observation"][2:] != batches[0]["next", "observation"][2:]).any()


def test_mixing_collector_state_dict_keeps_the_waiting_episodes() -> None:
    task, demos = box_push_demos()
    a = mixer_of(task, demos, RecordingSource(task, 4), 0.5, 4)
    it = iter(a)
    next(it)
    state = a.state_dict()
    expected = next(it)
    b = mixer_of(task, demos, RecordingSource(task, 4), 0.5, 4)
    b.load_state_dict(state)
    got = next(iter(b))
    assert b.online_frames == a.online_frames == 4 * task.horizon, "served from the waiting episodes"
    torch.testing.assert_close(got["observation"], expected["observation"])
    assert torch.equal(got[TRAJ_IDS], expected[TRAJ_IDS])


def generic_loop(collector, batches: int, buffer=None) -> list:
    """What a training script does with any TorchRL collector."""
    seen = []
    collector.set_seed(7)
    for i, batch in enumerate(collector):
        if buffer is None:
            assert batch.numel() == collector.requested_frames_per_batch
            assert batch.batch_size[-1] == collector.frames_per_batch
            ids = batch[TRAJ_IDS]
            assert ids.shape == batch.batch_size and (ids >= 0).all()
        else:
            assert batch is None
        seen.append(batch)
        collector.update_policy_weights_()
        if i + 1 == batches:
            break
    collector.shutdown()
    return seen


def test_collectors_work_in_a_generic_torchrl_loop() -> None:
    from torchrl.collectors import Collector

    from jacta_rl.networks import make_actor_critic

    task, demos = box_push_demos()
    env = JactaEnv(task, num_envs=2, device="cpu")
    actor, _ = make_actor_critic(task.nq + task.nv, task.nu, hidden=16, depth=1)

    def stock():
        return Collector(env, actor, frames_per_batch=2 * task.horizon, total_frames=-1)

    collectors = [
        stock(),
        PlannerCollector(demos, task.horizon, episodes_per_batch=2),
        mixer_of(task, demos, stock(), 0.5, 2),
    ]
    for collector in collectors:
        generic_loop(collector, batches=2)
    for make in (
        lambda rb: PlannerCollector(demos, task.horizon, episodes_per_batch=2, replay_buffer=rb),
        lambda rb: mixer_of(task, demos, RecordingSource(task, 2), 0.5, 2, replay_buffer=rb),
    ):
        buffer = ReplayBuffer(storage=LazyTensorStorage(10_000), batch_size=8)
        collector = make(buffer)
        generic_loop(collector, batches=2, buffer=buffer)
        assert len(buffer) == 2 * collector.requested_frames_per_batch
        assert buffer[:][TRAJ_IDS].unique().numel() == 4, "each episode keeps its own id"


def test_mixing_collector_seeds_and_updates_both_sources() -> None:
    task, demos = box_push_demos()
    source = RecordingSource(task, 2)
    mixer = mixer_of(task, demos, source, 1.0, 2)
    assert mixer.set_seed(3) == 4
    mixer.update_policy_weights_()
    assert source.calls == [("set_seed", 3), ("update_policy_weights_", ())]
    fresh = PlannerCollector(demos, task.horizon, episodes_per_batch=2, seed=3)
    torch.testing.assert_close(next(iter(mixer))["observation"], next(iter(fresh))["observation"])


def test_planner_and_collector_batches_extend_one_stock_storage_with_the_same_keys() -> None:
    # PlannerCollector batches lacked the root done flags a Collector batch carries: a LazyTensorStorage extended
    # from both left uninitialised memory in the demo rows for those keys, without a word
    from torchrl.collectors import Collector
    from torchrl.data import TensorDictReplayBuffer

    task, demos = box_push_demos()
    env = JactaEnv(task, num_envs=2, device="cpu")
    online = Collector(env, None, frames_per_batch=2 * task.horizon, total_frames=-1)
    planner = PlannerCollector(demos, task.horizon, episodes_per_batch=2)
    online_batch, demo_batch = next(iter(online)), next(iter(planner))
    online.shutdown()
    assert set(demo_batch.keys(True, True)) == set(online_batch.keys(True, True))
    buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(1000))
    buffer.extend(online_batch.reshape(-1))
    buffer.extend(demo_batch.reshape(-1))
    demo_rows = buffer[2 * task.horizon :]
    for key in ("done", "terminated", "truncated", "invalid"):
        assert not demo_rows[key].any(), f"{key}: a demo episode ends only at its last step"
    assert demo_rows["next", "done"].sum() == 2


@pytest.mark.parametrize("horizon", [0, -3, 2.5])
def test_a_planner_collector_horizon_below_one_is_refused(horizon) -> None:
    # horizon=0 yielded [2, 0] batches; -3 failed in torch.arange ("upper bound and lower bound inconsistent")
    _, demos = box_push_demos()
    with pytest.raises(ValueError, match=rf"PlannerCollector: horizon must be an integer >= 1, got {horizon!r}"):
        PlannerCollector(demos, horizon, episodes_per_batch=2)


def test_collector_sizes_name_themselves() -> None:
    from jacta_rl.buffers import DemoSchedule
    from jacta_rl.collectors import MixingCollector

    task, demos = box_push_demos()
    with pytest.raises(ValueError, match="PlannerCollector: episodes per batch must be an integer >= 1, got 0"):
        PlannerCollector(demos, task.horizon, episodes_per_batch=0)
    with pytest.raises(ValueError, match="PlannerCollector: total_batches must be >= 1, or -1 for endless"):
        PlannerCollector(demos, task.horizon, episodes_per_batch=2, total_batches=0)
    with pytest.raises(ValueError, match="MixingCollector: horizon must be an integer >= 1, got 0"):
        MixingCollector(iter([]), None, DemoSchedule("none"), 2, 0)


def test_demo_padding_is_counted_apart_from_real_demo_transitions() -> None:
    # demo_frames counted horizon steps per demo episode: "25 % demo episodes" of 9-20 step demos padded to 75 were
    # about 5 % real demo transitions, unsaid
    task, demos = box_push_demos()
    one = demos[:1]  # every episode served is this demo
    length = int(one["mask"].sum())
    assert length < task.horizon, "the fixture's demo is shorter than the horizon: padded"
    planner = PlannerCollector(one, task.horizon, episodes_per_batch=2, total_batches=2)
    list(planner)
    assert planner.demo_transitions == 4 * length
    mixer = mixer_of(task, one, RecordingSource(task, episodes_per_batch=4), 0.5, 4, total_batches=3)
    list(mixer)
    assert mixer.demo_frames == 6 * task.horizon, "2 demo episodes in each of 3 batches, padding included"
    assert mixer.demo_transitions == 6 * length, "the real planner transitions among them"
    restored = mixer_of(task, one, RecordingSource(task, episodes_per_batch=4), 0.5, 4)
    restored.load_state_dict(mixer.state_dict())
    assert restored.demo_transitions == 6 * length
