"""tools/settle_demos.py: holding a demo's last setpoint on plain MuJoCo, and bad run folders."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import settle_demos

from jacta_warp.cli.plan import main as plan
from jacta_warp.task import load_task


def test_settling_reports_rest_pose_contacts_and_eq1(tmp_path) -> None:
    run = tmp_path / "run"
    args = ["task=box_push_friction", "device=cpu", "n_trees=2", "batch_per_tree=4", "max_nodes=80", "capacity=80"]
    assert plan([*args, "render=false", "quiet=true", f"out={run}"]) == 0
    report = settle_demos.main([str(run), "--seconds", "0.5"])
    summary = json.loads((run / "summary.json").read_text())
    assert len(report["demos"]) == summary["demos"]["count"]
    assert json.loads((run / "settled.json").read_text()) == report
    for demo in report["demos"]:
        assert all(math.isfinite(v) for v in demo["after"]["object_qpos"])
        assert isinstance(demo["after"]["touches"], list)
    assert report["success_after_settling"] == [d["after"]["goal_ratio"] <= 0.05 for d in report["demos"]]


def test_the_throw_goal_rests_on_the_shelf_and_misses_do_not() -> None:
    task = load_task("planar_hand_throw")
    fingers = np.zeros(task.nu)
    goal = task.goal_qpos.double().numpy()
    on_shelf = settle_demos.settle(task, goal, np.zeros(task.nv), fingers, 1.0)
    assert on_shelf["after"]["touches"] == ["shelf"] and on_shelf["after"]["goal_ratio"] < 1e-2
    bridging = goal.copy()
    bridging[task.object_qpos.numpy()[:2]] = 0.78, 0.4  # lying, above the gap between fingertip and shelf
    across = settle_demos.settle(task, bridging, np.zeros(task.nv), fingers, 1.0)
    assert "shelf" in across["after"]["touches"] and "right_distal_geom" in across["after"]["touches"]
    assert across["after"]["goal_ratio"] > task.spec.success_threshold
    beyond = goal.copy()
    beyond[task.object_qpos.numpy()[:2]] = 1.7, 0.4  # past the shelf's far end
    fallen = settle_demos.settle(task, beyond, np.zeros(task.nv), fingers, 1.0)
    assert fallen["after"]["touches"] == ["floor"]
    assert fallen["after"]["goal_ratio"] > task.spec.success_threshold


def test_a_folder_without_demos_is_refused(tmp_path) -> None:
    with pytest.raises(SystemExit):
        settle_demos.main([str(tmp_path)])


def test_eq1_is_measured_from_the_demos_own_start_and_goal() -> None:
    task = load_task("box_push")  # starts and goals drawn from boxes: a demo's are not the nominal ones
    start = np.array([0.3, 8.7, 0.0, 0.0])
    goal = np.array([0.0, 11.4, 0.0, 0.0])
    held = settle_demos.settle(task, start[:2], start[2:], start[:1], 0.1, reference=(start, goal))
    assert held["before"]["goal_ratio"] == pytest.approx(1.0)
    nominal = settle_demos.settle(task, start[:2], start[2:], start[:1], 0.1)
    assert nominal["before"]["goal_ratio"] == pytest.approx((11.0 - 8.7) / (11.0 - 9.0))
