"""Goal sampling on box_push_2d_friction: task goal under full bias, else feasible random states in the state box."""

from __future__ import annotations

import dataclasses

import pytest
import torch
from conftest import cached_task

from jacta_warp.planner.goals import GoalSampler
from jacta_warp.sim import BatchedSim

N_TREES, CANDIDATES, MAX_PENETRATION = 8, 16, 1e-3


@pytest.fixture(scope="module")
def sampler() -> GoalSampler:
    return GoalSampler(
        cached_task("box_push_2d_friction"), N_TREES, CANDIDATES, MAX_PENETRATION, device=torch.device("cpu")
    )


@pytest.fixture(scope="module")
def checker() -> BatchedSim:
    return BatchedSim(cached_task("box_push_2d_friction"), N_TREES, "cpu")


def _gen(seed: int) -> torch.Generator:
    return torch.Generator().manual_seed(seed)


def test_full_bias_returns_the_task_goal(sampler: GoalSampler) -> None:
    task = cached_task("box_push_2d_friction")
    qpos, qvel = sampler.sample(1.0, _gen(0))
    assert qpos.shape == (N_TREES, task.nq) and qvel.shape == (N_TREES, task.nv)
    assert torch.equal(qpos, task.goal_qpos.expand(N_TREES, -1))
    assert torch.equal(qvel, task.goal_qvel.expand(N_TREES, -1))


def test_zero_bias_goals_are_feasible_distinct_states_in_the_box(sampler: GoalSampler, checker: BatchedSim) -> None:
    task = cached_task("box_push_2d_friction")
    for seed in range(10):
        qpos, qvel = sampler.sample(0.0, _gen(seed))
        assert ((qpos >= task.qpos_lower) & (qpos <= task.qpos_upper)).all()
        assert ((qvel >= task.qvel_lower) & (qvel <= task.qvel_upper)).all()
        assert not (qpos == task.goal_qpos).all(-1).any()
        assert torch.unique(qpos, dim=0).shape[0] == N_TREES
        assert (checker.penetration(qpos) <= MAX_PENETRATION).all()


def test_penetrating_candidates_are_rejected(checker: BatchedSim) -> None:
    # a narrow box around the pusher where most states overlap pusher and box
    base = cached_task("box_push_2d_friction")
    lower, upper = torch.tensor([0.9, -0.1, 0.9, -0.1]), torch.tensor([1.1, 0.1, 1.3, 0.1])
    task = dataclasses.replace(base, qpos_lower=lower, qpos_upper=upper)
    raw = lower + torch.rand(N_TREES, 4, generator=_gen(0)) * (upper - lower)
    assert (checker.penetration(raw) > MAX_PENETRATION).sum() >= N_TREES // 4  # the check has work to do
    narrow = GoalSampler(task, N_TREES, CANDIDATES, MAX_PENETRATION, device=torch.device("cpu"))
    for seed in range(5):
        qpos, _ = narrow.sample(0.0, _gen(seed))
        assert ((qpos >= lower) & (qpos <= upper)).all()  # random goals, not the task goal
        assert (checker.penetration(qpos) <= MAX_PENETRATION).all()


def test_the_state_box_is_covered(sampler: GoalSampler) -> None:
    task = cached_task("box_push_2d_friction")
    qpos = torch.cat([sampler.sample(0.0, _gen(seed))[0] for seed in range(20)])
    span = task.qpos_upper - task.qpos_lower
    assert ((qpos.amin(0) - task.qpos_lower) < 0.2 * span).all()
    assert ((task.qpos_upper - qpos.amax(0)) < 0.2 * span).all()


def test_partial_bias_mixes_task_goal_and_random_goals(sampler: GoalSampler) -> None:
    task = cached_task("box_push_2d_friction")
    is_task_goal = torch.cat([(sampler.sample(0.5, _gen(seed))[0] == task.goal_qpos).all(-1) for seed in range(40)])
    assert abs(is_task_goal.double().mean().item() - 0.5) < 0.1  # 320 trees: σ = 0.028


def test_same_seed_gives_same_goals(sampler: GoalSampler) -> None:
    a_qpos, a_qvel = sampler.sample(0.0, _gen(7))
    b_qpos, b_qvel = sampler.sample(0.0, _gen(7))
    c_qpos, _ = sampler.sample(0.0, _gen(8))
    assert torch.equal(a_qpos, b_qpos) and torch.equal(a_qvel, b_qvel)
    assert not torch.equal(a_qpos, c_qpos)
