"""JactaEnv: TorchRL specs, Eq. 1 reward, truncation at the horizon, masked resets, demo-compatible keys."""

from __future__ import annotations

import pytest
import torch
from torchrl.envs.utils import check_env_specs

from jacta_rl.env import JactaEnv


@pytest.fixture(scope="module")
def env() -> JactaEnv:
    return JactaEnv("box_push_friction", num_envs=3, device="cpu")


def test_specs_pass_torchrl_checks(env: JactaEnv) -> None:
    check_env_specs(env)


def test_reward_is_zero_exactly_at_success(env: JactaEnv) -> None:
    td = env.reset()
    # world 0's box 2 cm short of the goal: d(s, g) / d(s0, g) = 0.02 / 1.0 <= ε = 0.05
    state = env.sim.get_state()
    state["qpos"][0, 1] = 1.5 - 0.02
    env.sim.set_state(state)
    out = env.step(td.set("action", torch.zeros(3, 1)))
    assert out["next", "success"][:, 0].tolist() == [True, False, False]
    assert out["next", "reward"][:, 0].tolist() == [0.0, -1.0, -1.0]


def test_truncation_at_the_task_horizon(env: JactaEnv) -> None:
    horizon = env.task.horizon
    rollout = env.rollout(horizon + 2, break_when_any_done=False)
    truncated = rollout["next", "truncated"][..., 0]
    assert not truncated[:, : horizon - 1].any()
    assert truncated[:, horizon - 1].all()
    assert not rollout["next", "terminated"].any()


def test_reset_mask_only_resets_masked_worlds(env: JactaEnv) -> None:
    td = env.reset()
    td = env.step(td.set("action", torch.ones(3, 1)))["next"]
    moved = td["observation"].clone()
    reset = env.reset(td.set("_reset", torch.tensor([[True], [False], [True]])))
    start = torch.cat((env.task.start_qpos, env.task.start_qvel))
    torch.testing.assert_close(reset["observation"][0], start)
    torch.testing.assert_close(reset["observation"][1], moved[1])


def test_sampled_goals_differ_and_respect_bounds() -> None:
    env = JactaEnv("box_push_2d_friction", num_envs=4, device="cpu", goal_bias=0.0, seed=3)
    goal = env.reset()["goal"]
    nq = env.task.nq
    assert (goal[:, :nq] >= env.task.qpos_lower - 1e-6).all() and (goal[:, :nq] <= env.task.qpos_upper + 1e-6).all()
    assert not torch.allclose(goal[0], goal[1])


def test_online_transitions_have_the_demo_layout(env: JactaEnv) -> None:
    """The keys and trailing shapes a demonstration carries (jacta_warp.planner.demos)."""
    rollout = env.rollout(3)
    nq, nv, nu = env.task.nq, env.task.nv, env.task.nu
    expected = {
        "observation": (nq + nv,),
        "goal": (nq + nv,),
        "action": (nu,),
        ("next", "observation"): (nq + nv,),
        ("next", "reward"): (1,),
        ("next", "success"): (1,),
        ("next", "done"): (1,),
        ("next", "terminated"): (1,),
        ("next", "truncated"): (1,),
    }
    for key, shape in expected.items():
        assert tuple(rollout[key].shape[2:]) == shape, key
