"""Demonstrations: layout, exact replay, and transitions that the base-step control reproduces."""

from __future__ import annotations

import pytest
import torch
from conftest import cached_task, retargeting_task

from jacta_warp.backends import make_sim
from jacta_warp.cli.plan import demo_targets
from jacta_warp.planner.config import load_planner_config
from jacta_warp.planner.demos import DemoTarget, extract_demos, load_demos, save_demos
from jacta_warp.planner.search import Search


@pytest.mark.parametrize("multi_step", ["ramp", "retarget"])
def test_demos_replay_the_tree_and_step_like_the_base_control(tmp_path, multi_step: str) -> None:
    task = cached_task("box_push_2d") if multi_step == "ramp" else retargeting_task("box_push_2d")
    config = load_planner_config(
        {"device": "cpu", "n_trees": 2, "batch_per_tree": 4, "capacity": 300, "max_nodes": 300}
    )
    search = Search(task, config)
    for _ in range(20):
        search.tick()
    goal_qpos, goal_qvel = search.task_goal_qpos, search.task_goal_qvel
    deepest = (search.tree.data["depth"] * search.tree.in_use()).argmax(dim=1).tolist()
    targets = [DemoTarget(t, n, goal_qpos[t], goal_qvel[t]) for t, n in enumerate(deepest)] + demo_targets(search)
    demos, replay_error = extract_demos(task, search.tree, targets, task.spec.success_threshold)
    assert replay_error.max() < 1e-5
    n, t = demos.batch_size
    assert n == len(targets)
    nq, nv, nu = task.nq, task.nv, task.nu
    assert demos["observation"].shape == (n, t, nq + nv) and demos["action"].shape == (n, t, nu)
    assert demos["next", "reward"].shape == (n, t, 1)
    lengths = demos["mask"].sum(1)
    # number of base steps = sum of k along the path
    for i, target in enumerate(targets):
        path = search.tree.path(target.tree, target.node)
        assert int(lengths[i]) == int(search.tree.data["k"][target.tree, path[1:]].sum())
    # the last real step is the only done one; rewards are 0 exactly on success
    done = demos["next", "done"][..., 0]
    assert (done.sum(1) == 1).all() and done[torch.arange(n), lengths - 1].all()
    torch.testing.assert_close(demos["next", "reward"], torch.where(demos["next", "success"], 0.0, -1.0))
    # each transition is one base step of the same control law: replay them all at once
    m = demos["mask"]
    obs, nxt = demos["observation"][m], demos["next", "observation"][m]
    # on the backend that grew the tree (mujoco on the CPU: every base step starts from a cold solver warm start,
    # so a base step replayed alone is the same physics; warp's float32 warm start within an action is not)
    sim = make_sim(task, obs.shape[0], "cpu", config.backend, max_action_steps=1)
    state = sim.default_state()
    state["qpos"], state["qvel"], state["setpoint"] = obs[:, :nq], obs[:, nq:], demos["setpoint"][m]
    out = sim.rollout(state, demos["action"][m] * task.action_magnitude, 1)
    torch.testing.assert_close(torch.cat((out["qpos"], out["qvel"]), -1), nxt, atol=1e-5, rtol=0)
    save_demos(demos, tmp_path / "demos", task)
    assert torch.equal(load_demos(tmp_path / "demos", task)["action"], demos["action"])


def test_no_success_past_the_end_of_a_demo() -> None:
    """A short demo ending at its goal (the end node's own state) pads with flags False, not success."""
    task = cached_task("box_push_2d")
    config = load_planner_config(
        {"device": "cpu", "n_trees": 1, "batch_per_tree": 4, "capacity": 300, "max_nodes": 300}
    )
    search = Search(task, config)
    for _ in range(20):
        search.tick()
    data = search.tree.data
    depth = torch.where(search.tree.in_use()[0], data["depth"][0], -1)
    deep, shallow = int(depth.argmax()), int(torch.where(depth > 0, depth, 10**9).argmin())
    goal = search.task_goal_qpos[0], search.task_goal_qvel[0]
    targets = [DemoTarget(0, deep, *goal), DemoTarget(0, shallow, data["qpos"][0, shallow], data["qvel"][0, shallow])]
    demos, _ = extract_demos(task, search.tree, targets, task.spec.success_threshold)
    mask, success = demos["mask"], demos["next", "success"][..., 0]
    assert not mask[1].all()  # the shallow demo is shorter than the deep one
    assert success[1, mask[1].sum() - 1]  # it ends at its goal
    assert not (success & ~mask).any()
