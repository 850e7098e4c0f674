"""Demo episodes (cut / pad to the horizon) and the demo-mixing schedules."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from jacta_rl.buffers import DemoSchedule, demo_episodes


def fake_demos(lengths: list[int], t_max: int = 6) -> TensorDict:
    """Two demos with state = step index (so cutting and padding are visible), state dim 2, nu 1."""
    n = len(lengths)
    steps = torch.arange(t_max, dtype=torch.float32)[None, :, None].expand(n, t_max, 2)
    mask = torch.arange(t_max)[None] < torch.tensor(lengths)[:, None]
    success = (torch.arange(t_max)[None] == torch.tensor(lengths)[:, None] - 1)[..., None]
    return TensorDict(
        {
            "observation": steps.clone(),
            "goal": torch.ones(n, t_max, 2),
            "action": steps[..., :1] + 0.5,
            "setpoint": torch.zeros(n, t_max, 1),
            "mask": mask,
            "next": {
                "observation": steps + 1,
                "reward": torch.where(success, 0.0, -1.0),
                "success": success,
                "done": success.clone(),
                "terminated": torch.zeros_like(success),
                "truncated": success.clone(),
            },
        },
        batch_size=[n, t_max],
    )


def test_long_demos_keep_their_last_steps_and_short_ones_are_padded_with_the_start() -> None:
    episodes = demo_episodes(fake_demos([6, 2]), horizon=4)
    assert episodes.batch_size == torch.Size([2, 4])
    # long demo (6 steps): steps 2..5 remain
    assert episodes["observation"][0, :, 0].tolist() == [2.0, 3.0, 4.0, 5.0]
    assert episodes["next", "reward"][0, :, 0].tolist() == [-1.0, -1.0, -1.0, 0.0]
    # short demo (2 steps): two padding steps at the start state with a zero action, then the demo
    assert episodes["observation"][1, :, 0].tolist() == [0.0, 0.0, 0.0, 1.0]
    assert episodes["next", "observation"][1, :, 0].tolist() == [0.0, 0.0, 1.0, 2.0]
    assert episodes["action"][1, :, 0].tolist() == [0.0, 0.0, 0.5, 1.5]
    assert episodes["next", "reward"][1, :, 0].tolist() == [-1.0, -1.0, -1.0, 0.0]
    # every episode ends (truncated) at the horizon, like an env rollout
    assert episodes["next", "truncated"][:, :, 0].tolist() == [[False, False, False, True]] * 2


@pytest.mark.parametrize("ratio", [0.25, 0.5])
def test_fixed_ratio_yields_its_proportion(ratio: float) -> None:
    schedule = DemoSchedule("fixed", ratio)
    counts = [schedule.demo_count(2, epoch=e, success_rate=0.0, cycle=c) for e in range(3) for c in range(50)]
    assert sum(counts) / (2 * len(counts)) == pytest.approx(ratio, abs=1e-9)
    assert all(0 <= c <= 2 for c in counts)


def test_decreasing_ratio_follows_success_and_initial_only_stops_after_epoch_0() -> None:
    decreasing = DemoSchedule("decreasing", 0.5)
    assert sum(decreasing.demo_count(4, 1, success_rate=0.5, cycle=c) for c in range(100)) == 100
    assert sum(decreasing.demo_count(4, 1, success_rate=1.0, cycle=c) for c in range(100)) == 0
    initial = DemoSchedule("initial")
    assert initial.demo_count(2, epoch=0, success_rate=0.0) == 2
    assert initial.demo_count(2, epoch=1, success_rate=0.0) == 0
    assert DemoSchedule("none").demo_count(2, epoch=0, success_rate=0.0) == 0
    with pytest.raises(ValueError, match="ratio"):
        DemoSchedule("fixed", 1.5)


def test_her_future_relabelling_uses_a_later_achieved_state() -> None:
    from conftest import cached_task

    from jacta_rl.buffers import her_relabel

    task = cached_task("box_push")  # state (pusher x, box x, velocities): weights on the box only
    n, t = 3, 5
    box = torch.arange(t, dtype=torch.float32) * 0.1 + 0.6
    obs = torch.zeros(n, t, 4)
    obs[..., 1] = box - 0.1
    nxt = obs.clone()
    nxt[..., 1] = box
    episodes = TensorDict(
        {
            "observation": obs,
            "goal": torch.tensor([0.0, 1.5, 0.0, 0.0]).expand(n, t, 4).clone(),
            "action": torch.zeros(n, t, 1),
            "next": {
                "observation": nxt,
                "reward": -torch.ones(n, t, 1),
            },
        },
        [n, t],
    )
    out = her_relabel(episodes, task, fraction=1.0, generator=torch.Generator().manual_seed(0))
    goal_box = out["goal"][..., 1]
    achieved_later = (goal_box[..., None] - nxt[:, None, :, 1]).abs() < 1e-6  # [n, t, t']
    for j in range(t):
        assert achieved_later[:, j, j:].any(-1).all(), "goal comes from the same or a later step"
    # the reward is recomputed: reaching the relabelled goal at this very step is a success
    same_step = (goal_box - nxt[..., 1]).abs() < 1e-6
    assert set(out["next", "reward"].unique().tolist()) <= {-1.0, 0.0}
    assert (out["next", "reward"][..., 0][same_step] == 0.0).all()
    untouched = her_relabel(episodes, task, fraction=0.0, generator=torch.Generator().manual_seed(0))
    torch.testing.assert_close(untouched["goal"], episodes["goal"])


def test_demo_transitions_fill_a_buffer_with_real_steps_only(tmp_path) -> None:
    from conftest import box_push_demos
    from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

    from jacta_rl.buffers import TRANSITION_KEYS, load_demo_transitions
    from jacta_warp.planner.demos import save_demos

    task, demos = box_push_demos()
    assert not demos["mask"].all(), "the fixture has demos of different lengths (padded rows)"
    save_demos(demos, tmp_path / "demos", task)
    transitions = load_demo_transitions(tmp_path / "demos", task)
    buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(10_000), batch_size=16)
    buffer.extend(transitions)
    stored = buffer[:]
    mask = demos["mask"]
    assert len(buffer) == int(mask.sum()) and set(stored.keys(True, True)) == {*TRANSITION_KEYS, "index"}
    torch.testing.assert_close(stored["observation"], demos["observation"][mask])
    torch.testing.assert_close(stored["next", "observation"], demos["next", "observation"][mask])
    torch.testing.assert_close(stored["next", "goal"], demos["goal"][mask])
    assert all(value.isfinite().all() for value in stored.values(True, True) if value.is_floating_point())
    assert int(stored["next", "done"].sum()) == demos.batch_size[0], "one episode end per demo, none from padding"
    assert not stored["next", "invalid"].any()
