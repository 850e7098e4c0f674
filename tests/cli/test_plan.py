"""jacta-plan end to end on a tiny box_push_friction search, and its error messages."""

from __future__ import annotations

import json

import pytest

from jacta_warp.cli.plan import main
from jacta_warp.planner.demos import load_demos


def test_plan_writes_a_complete_run_folder(tmp_path, capsys) -> None:
    out = tmp_path / "run"
    code = main(
        [
            "task=box_push_friction",
            "device=cpu",
            "n_trees=2",
            "batch_per_tree=4",
            "max_nodes=80",
            "capacity=120",
            "render=false",
            "quiet=true",
            f"out={out}",
        ]
    )
    assert code == 0
    # auto is MuJoCo's rollout on the CPU, which compiles nothing (the warp note would promise a minute's wait)
    assert "jacta-plan: box_push_friction: building 2 trees, mujoco backend\n" in capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    assert summary["task"] == "box_push_friction" and len(summary["progress"]) == 2
    assert summary["demos"]["count"] >= 1 and summary["demos"]["max_replay_error"] < 1e-5
    assert (out / "progress.png").stat().st_size > 0
    demos = load_demos(out / "demos")
    assert demos.batch_size[0] == summary["demos"]["count"]
    success = demos["next", "success"][..., 0]
    assert summary["demos"]["reaches_goal"] == success.any(1).tolist()
    last = [bool(success[i, n - 1]) for i, n in enumerate(demos["mask"].sum(1).tolist())]
    assert summary["demos"]["ends_at_goal"] == last
    assert not list(tmp_path.rglob("*.tmp*"))
    resumed = tmp_path / "resumed"
    code = main(
        [
            "task=box_push_friction",
            "device=cpu",
            "n_trees=2",
            "batch_per_tree=4",
            "max_nodes=120",
            "progress_threshold=1.0",  # box_push_friction trees may all reach 0.99 before the raised budget
            "capacity=120",
            "render=false",
            "quiet=true",
            f"resume={out}",
            f"out={resumed}",
        ]
    )
    assert code == 0
    assert max(json.loads((resumed / "summary.json").read_text())["nodes"]) > max(summary["nodes"])


def test_plan_reports_bad_input(capsys, tmp_path) -> None:
    assert main(["device=cpu"]) == 2
    assert "task" in capsys.readouterr().err
    assert main(["task=nope"]) == 2
    assert "unknown task 'nope'" in capsys.readouterr().err
    # a name too long for a file name was exit 1, "File name too long"; a path ran the task under that name
    assert main(["task=" + "x" * 5000]) == 2
    assert f"unknown task '{'x' * 60}... (5000 characters)': no folder of that name can" in capsys.readouterr().err
    for path in ("../envs/box_push_friction", "box_push_friction/", "./box_push_friction", "."):
        out = f"out={tmp_path / 'run'}"
        assert main([f"task={path}", "device=cpu", "max_nodes=10", "capacity=10", "render=false", out]) == 2
        err = capsys.readouterr().err
        assert f"unknown task {path!r}: a task is named by its folder in " in err and len(err.splitlines()) == 1
    assert main(["task=box_push_friction", "n_tres=3"]) == 2
    assert "n_tres: unknown key" in capsys.readouterr().err


@pytest.mark.parametrize("regularization", ["0", "1e-2"])
def test_goal_directed_draws_without_a_direction_are_counted_and_do_not_end_a_search(tmp_path, regularization) -> None:
    """box_push_friction out of contact: the box does not respond (robot weight 0), so BᵀQB = 0. With R = 0 the
    solve is singular; with R > 0 the optimum a_0* - a_0* is zero up to rounding. Both count as fallbacks."""
    out = tmp_path / "run"
    args = ["task=box_push_friction", "device=cpu", "n_trees=2", "batch_per_tree=4", "max_nodes=60", "capacity=60"]
    code = main([*args, f"goal_action_regularization={regularization}", "render=false", "quiet=true", f"out={out}"])
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    assert len(summary["goal_action_fallbacks"]) == 2 and sum(summary["goal_action_fallbacks"]) > 0
    assert max(summary["nodes"]) >= 60
