"""benchmarks/plateau_terms.py (the best node's distance split into weighted terms) and benchmarks/plan_wall_time.py
(one checkout's jacta-plan against another's, back to back)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch
from conftest import cached_task

from benchmarks import plan_wall_time, plateau_terms
from jacta_warp.planner.rewards import weighted_distance


def test_object_terms_sum_to_the_squared_distance() -> None:
    """The weighted squares of the object coordinates (and the robot's remainder) add up to d^2 of the planner."""
    task = cached_task("allegro_hand")
    qpos, qvel = task.start_qpos.clone(), torch.full((task.nv,), 0.3)
    qpos[task.object_qpos[2]] -= 0.1
    terms = plateau_terms.object_terms(task, qpos, qvel, task.goal_qpos, task.goal_qvel)
    d = weighted_distance(task, qpos, qvel, task.goal_qpos, task.goal_qvel)
    total = sum(terms["weighted_square"]) + terms["robot_weighted_square"]
    assert total == pytest.approx(float(d) ** 2, rel=1e-5)
    assert terms["diff"][2] == pytest.approx(-0.1, abs=1e-6)  # the cube's z
    assert terms["weighted_square"][5] == pytest.approx(10 * torch.pi**2, rel=1e-5)  # the turn about z still to go


def test_nodes_that_moved_the_object() -> None:
    task = cached_task("allegro_hand")
    nodes = task.start_qpos.repeat(3, 1)
    nodes[1, task.object_qpos[0]] += 2 * plateau_terms.MOVED
    nodes[2, task.robot_qpos[0]] += 0.5  # the hand moved, the cube did not
    moved = plateau_terms.qpos_moved(task, nodes, task.start_qpos)
    assert (moved > plateau_terms.MOVED).tolist() == [False, True, False]


def test_wall_time_runs_both_trees_alternating_and_compares_like_seeds(tmp_path: Path, monkeypatch) -> None:
    calls = []

    def fake_run(tree: Path, task: str, seed: int, out: Path, extra: list[str]) -> dict:
        calls.append((tree.name, seed))
        wall = 10.0 if tree.name == "base" else 5.0 * seed
        return {"wall_seconds": wall, "setup_seconds": 0.1, "search_seconds": 1.0, "nodes": 7 * seed}

    monkeypatch.setattr(plan_wall_time, "run_plan", fake_run)
    monkeypatch.setattr(plan_wall_time, "import_seconds", lambda tree: 2.0)
    base = tmp_path / "base"
    base.mkdir()
    out = tmp_path / "wall.json"
    plan_wall_time.main(["--baseline-tree", str(base), "--seeds", "1,2,3", "--out", str(out)])
    this = plan_wall_time.ROOT.name
    assert calls == [(this, 1), ("base", 1), ("base", 2), (this, 2), (this, 3), ("base", 3)], "alternating"
    report = json.loads(out.read_text())
    assert report["wall_ratio_this_over_baseline"] == {"per_seed": [0.5, 1.0, 1.5], "median": 1.0}
    assert report["same_search"] == [True, True, True]
    assert report["median"]["this"]["import_seconds"] == 2.0 and "versions" in report
