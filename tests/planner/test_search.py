"""The batched search: Alg. 2 parameter updates, determinism, save/load/continue, box_push_friction progress."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from conftest import cached_task

from jacta_warp.planner.config import load_planner_config
from jacta_warp.planner.search import Search


def small_search(task: str = "box_push_friction", **overrides) -> Search:
    config = {"device": "cpu", "n_trees": 2, "batch_per_tree": 4, "capacity": 400, "max_nodes": 400, **overrides}
    return Search(cached_task(task), load_planner_config(config))


def assert_same_trees(a: Search, b: Search) -> None:
    torch.testing.assert_close(a.tree.count, b.tree.count)
    used = a.tree.in_use()
    for key, value in a.tree.data.items():
        torch.testing.assert_close(value[used], b.tree.data[key][used], rtol=0, atol=0, msg=key)


def test_parameter_updates_follow_alg2() -> None:
    search = small_search(n_trees=1, batch_per_tree=3)
    search.beta[:] = 0.5
    search.n_e[:] = 2.0
    search.chain_left[:] = torch.tensor([[1, 2, 3]])
    search.chain_pos[:] = torch.tensor([[0, 1, 0]])
    search.chain_improved[:] = False
    done = torch.tensor([[True, True, False]])
    improved = torch.tensor([[False, True, False]])
    search._update_search_parameters(done, improved, torch.ones_like(done))
    assert search.chain_pos.tolist() == [[1, 2, 0]]
    assert search.chain_left.tolist() == [[0, 1, 3]]
    # new best at chain position 2: beta = beta_max, n_e = 0.95*2 + 0.05*(2+1); slot 0 ended without one
    assert search.beta.item() == pytest.approx(1.2 * 0.99)
    assert search.n_e.item() == pytest.approx(0.95 * 2 + 0.05 * 3 + 0.05)

    search.beta[:] = 0.5
    search.n_e[:] = 9.98
    search.chain_left[:] = 1
    search.chain_improved[:] = False
    done = torch.tensor([[True, True, False]])
    search._update_search_parameters(done, torch.zeros_like(done), torch.ones_like(done))
    assert search.beta.item() == pytest.approx(0.5 * 0.99**2)
    assert search.n_e.item() == pytest.approx(10.0)  # bounded by n_e,max
    search.beta[:] = 0.2
    search._update_search_parameters(done, torch.zeros_like(done), torch.ones_like(done))
    assert search.beta.item() == pytest.approx(0.2)  # bounded by beta_min


def test_same_seed_same_tree_and_different_seed_differs() -> None:
    a, b, c = small_search(seed=3), small_search(seed=3), small_search(seed=4)
    for _ in range(12):
        a.tick()
        b.tick()
        c.tick()
    assert_same_trees(a, b)
    assert not torch.equal(a.tree.data["action"], c.tree.data["action"])


@pytest.mark.parametrize("task", ["box_push_friction", "box_push"])  # box_push: start box, retarget law
def test_save_load_continue_equals_uninterrupted(tmp_path: Path, task: str) -> None:
    straight = small_search(task, seed=5)
    for _ in range(16):
        straight.tick()
    interrupted = small_search(task, seed=5)
    for _ in range(8):
        interrupted.tick()
    interrupted.save(tmp_path / "search")
    assert not (tmp_path / "search.tmp").exists()
    resumed = Search.load(tmp_path / "search", cached_task(task), interrupted.config)
    assert torch.equal(resumed.start_qpos, interrupted.start_qpos)
    assert torch.equal(resumed.start_distance, interrupted.start_distance)
    for _ in range(8):
        resumed.tick()
    assert_same_trees(straight, resumed)
    torch.testing.assert_close(straight.beta, resumed.beta)


def test_load_rejects_other_task_and_layout(tmp_path: Path) -> None:
    search = small_search()
    search.save(tmp_path / "s")
    with pytest.raises(ValueError, match="task 'box_push_friction'"):
        Search.load(tmp_path / "s", cached_task("box_push_2d_friction"))
    other = load_planner_config({"device": "cpu", "n_trees": 3, "batch_per_tree": 4, "capacity": 400, "max_nodes": 400})
    with pytest.raises(ValueError, match="n_trees"):
        Search.load(tmp_path / "s", cached_task("box_push_friction"), other)


def test_box_push_reaches_progress_095_in_a_small_budget() -> None:
    search = small_search(batch_per_tree=8, seed=0)
    status = search.run(progress_bar=False)
    assert (status.progress >= 0.95).all(), status
    assert status.nodes.max() <= 400


def test_goal_switching_rescores_the_tree() -> None:
    search = small_search(goal_bias=0.0, iterations_per_goal=2, demo_mode="per_goal", seed=1)
    for _ in range(10):
        search.tick()
    assert (search.goals_used > 0).all()
    assert search.goal_log, "replaced goals are logged with their closest node"
    task_goal = search.task_goal_qpos
    assert not torch.allclose(search.goal_qpos, task_goal)
    data, used = search.tree.data, search.tree.in_use()
    expected = search.score(data["qpos"], data["qvel"], data["sensor"], data["jacobian"])["reward"]
    # nodes added since the last switch were scored for the current goal, older ones were rescored
    torch.testing.assert_close(data["reward"][used], expected[used], atol=1e-4, rtol=1e-4)


def test_no_jacobian_worlds_when_no_reward_or_action_needs_them(tmp_path: Path, monkeypatch) -> None:
    import shutil

    import yaml

    from jacta_warp.task import load_task

    folder = tmp_path / "box_push_random"
    shutil.copytree(cached_task("box_push_friction").folder, folder)
    spec = yaml.safe_load((folder / "task.yaml").read_text())
    spec["reachability_weight"] = 0.0
    spec["planner"]["action_distribution"] = [1.0, 1.0, 0.0, 0.0]  # random and continuation only
    (folder / "task.yaml").write_text(yaml.safe_dump(spec))
    monkeypatch.setenv("JACTA_ENVS", str(tmp_path))
    task = load_task("box_push_random")
    search = Search(
        task,
        load_planner_config({"device": "cpu", "n_trees": 2, "batch_per_tree": 4, "capacity": 200, "max_nodes": 200}),
    )
    assert not search.with_jacobians and search.sim.nworld == 8
    for _ in range(6):
        search.tick()
    assert (search.tree.count > 1).all()
    assert (search.tree.data["reward_reachability"] == 0).all()
    assert set(search.tree.data["action_type"][search.tree.in_use()].tolist()) <= {0, 1}


def test_fixed_extension_horizon_gives_every_chain_that_many_extensions() -> None:
    search = small_search(n_trees=1, batch_per_tree=4, fixed_extension_horizon=3, seed=2)
    longest = 0
    for _ in range(30):
        search.tick()
        # an idle slot starts a fresh chain of exactly 3 extensions; n_e is not adapted
        assert ((search.chain_left >= 1) & (search.chain_left <= 3)).all()
        longest = max(longest, int(search.chain_pos.max()))
        assert search.n_e.tolist() == [3.0]
    assert longest == 2  # chains did continue from their own new nodes, up to the third extension
    varying = small_search(n_trees=1, batch_per_tree=4, seed=2)
    for _ in range(30):
        varying.tick()
    assert varying.n_e.item() != 1.0  # the default still adapts n_e (Alg. 2)


def test_equal_beta_bounds_hold_beta_fixed() -> None:
    search = small_search(beta_min=0.5, beta_max=0.5, seed=1)
    for _ in range(20):
        search.tick()
    assert search.beta.tolist() == [0.5, 0.5]


def test_action_distribution_overrides_the_tasks() -> None:
    search = small_search(action_distribution=[0.0, 0.0, 1.0, 0.0], seed=1)
    for _ in range(10):
        search.tick()
    data, used = search.tree.data, search.tree.in_use() & (search.tree.data["depth"] > 0)
    assert set(data["action_type"][used].tolist()) == {2}  # proximity only (task box_push_friction: [1, 1, 2, 2])
    # random and continuation only, and no reachability reward: no Jacobian worlds are simulated
    plain = small_search(action_distribution=[1.0, 1.0, 0.0, 0.0], reachability_scale=0.0)
    assert not plain.with_jacobians and plain.sim.nworld == 2 * 4


def test_reward_scales_multiply_the_task_weights() -> None:
    base = small_search(seed=1)
    scaled = small_search(seed=1, proximity_scale=4.0, reachability_scale=3.0)
    root, root_scaled = base.tree.data[:, 0], scaled.tree.data[:, 0]
    assert (root["reward_proximity"] < 0).all() and (root["reward_reachability"] < 0).all()
    torch.testing.assert_close(root_scaled["reward_proximity"], 2.0 * root["reward_proximity"])  # sqrt(4 Q_p)
    torch.testing.assert_close(root_scaled["reward_reachability"], 3.0 * root["reward_reachability"])
    torch.testing.assert_close(root_scaled["reward_distance"], root["reward_distance"])


def test_goals_switch_after_a_number_of_extensions() -> None:
    search = small_search(
        n_trees=1, batch_per_tree=1, goal_bias=0.0, iterations_per_goal=5, goal_switch_after="extensions"
    )
    for _ in range(40):
        search.tick()
        extensions = int(search.tree.count[0]) - 1  # nodes added besides the root
        assert int(search.goals_used[0]) == extensions // 5
    assert extensions >= 10


def test_nodes_whose_object_leaves_the_object_bounds_are_invalid(tmp_path: Path, monkeypatch) -> None:
    """A task's object_bounds make every node whose object lies outside them invalid: never selected, never the
    best node for progress (allegro_hand's cube dropped off the hand counted as 0.62 of the way before)."""
    import shutil

    import yaml

    from jacta_warp.task import load_task

    folder = tmp_path / "box_push_bounded"
    shutil.copytree(cached_task("box_push_friction").folder, folder)
    spec = yaml.safe_load((folder / "task.yaml").read_text())
    spec["object_bounds"] = {"qpos_lower": [0.0], "qpos_upper": [2.0]}  # the box's x
    (folder / "task.yaml").write_text(yaml.safe_dump(spec))
    monkeypatch.setenv("JACTA_ENVS", str(tmp_path))
    task = load_task("box_push_bounded")
    search = Search(task, load_planner_config({"device": "cpu", "n_trees": 2, "batch_per_tree": 4, "max_nodes": 50}))
    search.tick()
    t, s, p = 2, 4, search.worlds_per_slot
    end = search.sim.end_state()
    jac = search._differences(end).reshape(t, s)
    nominal = end.reshape(t, s, p)[:, :, 0]
    inside = search._new_nodes(nominal, jac, nominal["setpoint"], search.slot_node)
    assert inside["valid"].all()
    box_x = task.object_qpos[0]
    jac["qpos"][0, :, box_x] = 2.5  # tree 0's boxes beyond the bound, as if pushed past it
    jac["qpos"][1, :2, box_x] = -0.5  # two of tree 1's below it
    nodes = search._new_nodes(nominal, jac, nominal["setpoint"], search.slot_node)
    assert nodes["valid"].tolist() == [[False] * 4, [False, False, True, True]]
    # appended, such nodes are never selected and never the best node of a tree
    mask = torch.ones(t, s, dtype=torch.bool)
    index = search.tree.append(nodes, mask)
    search._update_bests(nodes, index, mask)
    chosen = search.tree.selectable_rewards()
    assert torch.isinf(chosen[0, index[0]]).all() and torch.isinf(chosen[1, index[1, :2]]).all()
    assert not bool(torch.isin(search.best_task_node[0], index[0]))
