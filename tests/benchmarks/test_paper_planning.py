"""benchmarks/paper planner experiments: the metric, the paper's settings, and a tiny run of each experiment."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from benchmarks.paper import planning
from benchmarks.paper.__main__ import main
from benchmarks.paper.figures import step_curve


def test_mean_progress_averages_the_step_curve_over_the_budget() -> None:
    # progress 0 for n = 1, 2; 0.5 for n = 3; 1.0 for n = 4 .. 6 (held after the search stopped at 4 nodes)
    assert planning.mean_progress([3, 4], [0.5, 1.0], budget=6) == pytest.approx((0.5 + 3 * 1.0) / 6)
    assert planning.mean_progress([1, 6], [0.0, 0.3], budget=6) == pytest.approx(0.3 / 6)
    assert planning.mean_progress([1], [0.0], budget=10) == 0.0
    assert step_curve([3, 4], [0.5, 1.0], np.arange(1, 7)).tolist() == [0.0, 0.0, 0.5, 1.0, 1.0, 1.0]


def test_improvement_trace_keeps_the_points_where_progress_changed() -> None:
    history = [(1, 0.1, [1], [0.0]), (2, 0.2, [3], [0.0]), (3, 0.3, [5], [0.4]), (4, 0.4, [7], [0.4])]
    assert planning.improvement_trace(history) == {
        "nodes": [1, 5, 7],
        "progress": [0.0, 0.4, 0.4],
        "seconds": [0.1, 0.3, 0.4],
    }


def test_settings_are_the_papers() -> None:
    sub_goals = planning.EXPERIMENTS["ablation_subgoals"]
    settings = {s.label: s.overrides for s in sub_goals.settings(list(sub_goals.default_values), 900)}
    assert list(settings) == ["1/900", "3/300", "10/90", "30/30", "90/10", "300/3", "900/1"]
    assert settings["900/1"] == {"n_goals": 899, "iterations_per_goal": 1}
    assert settings["1/900"] == {"n_goals": 1, "iterations_per_goal": 900}
    assert sub_goals.base == {"goal_bias": 0.0, "goal_switch_after": "extensions"} and sub_goals.nodes == 901
    actions = planning.EXPERIMENTS["ablation_actions"]
    combos = {s.label: s for s in actions.settings(["rpg", "p", "r", "task"], 0)}
    assert combos["rpg"].overrides == {"action_distribution": [1.0, 0.0, 1.0, 1.0]}  # continuation off
    assert combos["p"].overrides == {"action_distribution": [0.0, 0.0, 1.0, 0.0]}
    assert combos["r"].baseline and combos["task p_a"].overrides == {} and combos["task p_a"].reference
    with pytest.raises(SystemExit, match="combinations of r, p, g"):
        actions.settings(["rc"], 0)
    beta = planning.EXPERIMENTS["ablation_beta"].settings(["0.05"], 0)
    assert beta[0].overrides == {"beta_min": 0.05, "beta_max": 0.05} and beta[-1].baseline
    horizon = planning.EXPERIMENTS["ablation_horizon"].settings(["3"], 0)
    assert horizon[0].overrides == {"fixed_extension_horizon": 3} and horizon[-1].overrides == {}
    rewards = planning.EXPERIMENTS["ablation_rewards"].settings(["0", "1", "10"], 0)
    assert len(rewards) == 9 and [s.point for s in rewards if s.baseline] == [(1.0, 1.0)]


@pytest.mark.parametrize(
    ("experiment", "values", "settings"),
    [
        ("fig2", None, 1),
        ("ablation_horizon", "1,3", 3),
        ("ablation_beta", "0.2,2", 3),
        ("ablation_subgoals", "1,8", 2),
        ("ablation_actions", "r,pg", 2),
        ("ablation_rewards", "0,1", 4),
    ],
)
def test_each_planner_experiment_runs_resumes_and_writes_its_figure(
    experiment: str, values: str | None, settings: int, tmp_path: Path, capsys
) -> None:
    argv = [experiment, "--tasks", "box_push", "--seeds", "1", "--nodes", "17", "--quiet"]
    argv += ["--runs", str(tmp_path / "runs"), "--out", str(tmp_path / "out")] + (
        ["--values", values] if values else []
    )
    result = main(argv)
    written = json.loads((tmp_path / "out" / f"{experiment}_cpu.json").read_text())
    assert (tmp_path / "out" / f"{experiment}_cpu.png").stat().st_size > 0
    assert written["command"].endswith(" ".join(argv)) and written["versions"]["mujoco_warp"]
    assert len(written["units"]) == len(written["settings"]) == settings
    record = written["units"][0]["record"]
    assert record["config"]["max_nodes"] == 17 and record["config"]["n_trees"] == 1
    assert record["trace"]["nodes"][-1] == record["nodes"] <= 17
    summary = written["summary"]["box_push"]
    assert set(summary) == {s["label"] for s in written["settings"]}
    assert all(0.0 <= e["mean"] <= 1.0 for e in summary.values())
    assert result["summary"] == written["summary"]
    units = sorted((tmp_path / "runs" / "planner" / "box_push").glob("*.json"))
    capsys.readouterr()
    main(argv)  # everything is done: no search runs again, the same units are read back
    assert "searching" not in capsys.readouterr().out
    assert sorted((tmp_path / "runs" / "planner" / "box_push").glob("*.json")) == units


def test_sub_goal_units_switch_goals_by_extensions(tmp_path: Path) -> None:
    argv = ["ablation_subgoals", "--tasks", "box_push", "--seeds", "1", "--nodes", "13", "--values", "4", "--quiet"]
    result = main([*argv, "--runs", str(tmp_path), "--out", str(tmp_path)])
    config = result["units"][0]["record"]["config"]
    assert (config["n_goals"], config["iterations_per_goal"], config["batch_per_tree"]) == (3, 3, 1)
    assert (config["goal_bias"], config["goal_switch_after"]) == (0.0, "extensions")


def test_bad_options_are_one_line_errors(tmp_path: Path) -> None:
    with pytest.raises(SystemExit, match="--planner: unknown key n_tree"):
        main(["fig2", "--planner", "n_tree=2", "--runs", str(tmp_path)])
    with pytest.raises(SystemExit, match="beta_min"):
        main(["fig2", "--planner", "beta_min=-1", "--runs", str(tmp_path)])
    with pytest.raises(SystemExit, match="--train"):
        main(["fig3", "--train", "epoch=3", "--runs", str(tmp_path)])


@pytest.mark.slow  # two spawned worker processes import torch and warp
def test_jobs_run_units_in_worker_processes_with_the_same_results(tmp_path: Path) -> None:
    argv = ["ablation_horizon", "--tasks", "box_push", "--seeds", "2", "--nodes", "15", "--values", "2", "--quiet"]
    one = main([*argv, "--runs", str(tmp_path / "a"), "--out", str(tmp_path / "a")])
    two = main([*argv, "--jobs", "2", "--runs", str(tmp_path / "b"), "--out", str(tmp_path / "b")])
    traces = [[u["record"]["trace"]["progress"] for u in r["units"]] for r in (one, two)]
    assert traces[0] == traces[1] and len(traces[0]) == 4  # a search is deterministic in any process


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["fig2", "--tasks", "no_such_task"], "--tasks: unknown task 'no_such_task'"),
        (["fig2", "--tasks", ","], "--tasks: no task given"),
        (["fig2", "--tasks", "box_push", "--nodes", "box_psuh=50"], "--nodes: budget for box_psuh"),
        (["ablation_beta", "--tasks", "box_push", "--values", "x"], "--values: ablation_beta cannot read x"),
        (["ablation_horizon", "--tasks", "box_push", "--values", "0"], "--values: setting n_e=0"),
        (["ablation_beta", "--tasks", "box_push", "--values", "-1"], "--values: setting β=-1"),
        (["table_timing", "--tasks", "box_push", "--values", "ddpg"], "--values: table_timing varies nothing"),
        # these four ran every unit: fig2 ignored --values, a repeated task counted its units twice in the
        # means, and a bad device or a tag with a slash failed with a traceback (the tag only at the end)
        (["fig2", "--tasks", "box_push", "--values", "abc"], "--values: fig2 varies nothing"),
        (["fig2", "--tasks", "box_push,box_push"], "--tasks: box_push is given twice"),
        (["fig2", "--tasks", "box_push", "--device", "bogus"], "--device: device='bogus' is not a device"),
        (["fig2", "--tasks", "box_push", "--tag", "a/b"], "--tag 'a/b': a result file suffix"),
    ],
)
def test_bad_tasks_budgets_and_values_fail_before_any_unit(argv: list[str], message: str, tmp_path: Path) -> None:
    with pytest.raises(SystemExit, match=message):
        main([*argv, "--runs", str(tmp_path), "--out", str(tmp_path)])
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize(
    "option",
    [
        ["--epochs", "-1"],
        ["--epochs", "0"],
        ["--imitation-steps", "-5"],
        ["--batch-per-tree", "0"],
        ["--nodes", "1"],
        ["--nodes", "0"],
        ["--nodes", "box_push=50,box_push=60"],  # the last budget won, unsaid
    ],
)
def test_counts_below_their_least_are_usage_errors(option: list[str], tmp_path: Path, capsys) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["fig3", "--tasks", "box_push", *option, "--runs", str(tmp_path), "--out", str(tmp_path)])
    assert exit_info.value.code == 2
    assert option[0] in capsys.readouterr().err
    assert not any(tmp_path.iterdir())
