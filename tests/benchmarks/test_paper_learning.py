"""benchmarks/paper learning experiments and tables: a tiny run of each, sharing one runs folder (so the
later experiments reuse the demo-planning and training units of the earlier ones), and their bookkeeping."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from benchmarks.paper import learning, tables
from benchmarks.paper.__main__ import main

TINY = ["--tasks", "box_push_friction", "--seeds", "1", "--nodes", "150", "--plan", "n_trees=2", "--epochs", "1"]
TINY += ["--train", "cycles=1", "updates=1", "eval_episodes=1", "--imitation-steps", "5", "--quiet"]


@pytest.fixture(scope="module")
def folders(tmp_path_factory) -> list[str]:
    root = tmp_path_factory.mktemp("paper")
    return ["--runs", str(root / "runs"), "--out", str(root / "out")]


def out_file(folders: list[str], name: str) -> Path:
    return Path(folders[3]) / name


def test_fig3_runs_demos_imitation_and_ddpg_over_total_actions(folders: list[str]) -> None:
    result = main(["fig3", *TINY, *folders])
    written = json.loads(out_file(folders, "fig3_cpu.json").read_text())
    assert out_file(folders, "fig3_cpu.png").stat().st_size > 0
    assert [s["name"] for s in written["settings"]] == ["demos25", "imitation", "ddpg"]
    runs = {r["setting"]: r for r in written["runs"]}
    plan = json.loads((Path(runs["demos25"]["plan_folder"]) / "summary.json").read_text())
    nodes = sum(plan["nodes"]) - 2  # node expansions: the roots are not actions
    assert len(plan["nodes"]) == 2 and 0 < nodes < 300
    # total actions: online env steps plus every node the demo-planning search added, for demo settings only
    for name, planner in (("demos25", nodes), ("imitation", nodes), ("ddpg", 0)):
        run = runs[name]
        assert run["planner_actions"] == planner
        steps = [row["env_steps"] for row in run["history"]]
        assert run["actions"] == [s + planner for s in steps]
        assert len(run["history"]) == 1 and run["config"]["epochs"] == 1
    assert runs["imitation"]["config"]["imitation_steps"] == 5 and runs["ddpg"]["config"]["demos"] is None
    assert written["summary"]["box_push_friction"]["ddpg"]["runs"] == 1
    assert result["summary"] == written["summary"]


def test_her_and_demo_schedules_reuse_the_shared_units(folders: list[str], capsys) -> None:
    main(["her", *TINY, *folders])
    output = capsys.readouterr().out
    assert "demos25 seed 0: done before" in output and "ddpg seed 0: done before" in output
    written = json.loads(out_file(folders, "her_cpu.json").read_text())
    her80 = next(r for r in written["runs"] if r["setting"] == "her80")
    assert her80["config"]["her_fraction"] == 0.8 and her80["planner_actions"] == 0
    main(["demo_schedule", *TINY, *folders])
    schedules = json.loads(out_file(folders, "demo_schedule_cpu.json").read_text())
    strategies = {r["setting"]: r["config"]["demo_strategy"] for r in schedules["runs"]}
    assert strategies == {"demos25": "fixed", "decreasing": "decreasing", "initial": "initial"}
    assert out_file(folders, "demo_schedule_cpu.png").stat().st_size > 0


def test_tables_read_the_figure_units(folders: list[str]) -> None:
    timing = main(["table_timing", *TINY, *folders])
    (row,) = timing["rows"]
    assert (row["observation_dim"], row["action_dim"]) == (8, 1)  # the paper's Table 6 dimensions of box push
    # box_push_friction (whose tiny budget plans demos) is not a task of the paper: no paper row beside it
    assert row["paper"] is None and len(row["multiple_solutions_s"]) == 1
    assert tables.PAPER_TIMING["box_push"][0] == 3.1 and tables.PAPER_LENGTHS["box_push"] == (80.4, 59.4)
    assert row["policy_training_min"][0] > 0
    assert "| box_push_friction |" in out_file(folders, "table_timing_cpu.md").read_text()
    lengths = main(["table_lengths", *TINY, *folders])
    (row,) = lengths["rows"]
    assert row["planner"][0]["demos"] == 2 and all(s >= 1 for s in row["planner"][0]["steps"])
    assert row["policy"][0]["episodes"] == 10
    assert out_file(folders, "table_lengths_cpu.md").is_file()


def test_pretraining_settings_reuse_fig3_units_and_record_pi_il_alone(folders: list[str], capsys) -> None:
    main(["pretraining", *TINY, *folders])
    output = capsys.readouterr().out
    assert all(f"{name} seed 0: done before" in output for name in ("demos25", "imitation", "ddpg"))
    written = json.loads(out_file(folders, "pretraining_cpu.json").read_text())
    runs = {r["setting"]: r for r in written["runs"]}
    assert runs["il_policy"]["config"]["pretrain_critic"] is False and runs["imitation"]["config"]["pretrain_critic"]
    assert runs["il_demos25"]["config"]["demo_strategy"] == "fixed"
    for name in ("il_policy", "imitation", "il_demos25"):
        assert runs[name]["config"]["imitation_steps"] == 5
        assert 0.0 <= runs[name]["imitation_only"]["success_rate"] <= 1.0
    assert runs["il_policy"]["imitation_only"]["loss_value"] == 0.0  # setting (1) leaves the critic untrained
    assert runs["ddpg"]["imitation_only"] is None and runs["demos25"]["imitation_only"] is None
    assert out_file(folders, "pretraining_cpu.png").stat().st_size > 0


def test_demo_ratio_runs_the_ratios_and_reuses_fig3_units(folders: list[str], capsys) -> None:
    main(["demo_ratio", *TINY, *folders])
    output = capsys.readouterr().out
    assert "demos25 seed 0: done before" in output and "ddpg seed 0: done before" in output
    written = json.loads(out_file(folders, "demo_ratio_cpu.json").read_text())
    ratios = {r["setting"]: r["config"]["demo_ratio"] for r in written["runs"] if r["config"]["demos"]}
    assert ratios == {"demos10": 0.1, "demos25": 0.25, "demos50": 0.5, "demos75": 0.75, "demos100": 1.0}
    assert all(len(e["mean_success_over_training"]) == 1 for e in written["summary"]["box_push_friction"].values())


def test_imitation_only_table_evaluates_pi_il_without_an_epoch(folders: list[str]) -> None:
    result = main(["table_imitation", *TINY, *folders])  # --epochs 1 does not give il_only an epoch
    (row,) = result["rows"]
    (seed,) = row["seeds"]
    (folder,) = (Path(folders[1]) / "train" / "box_push_friction").glob("il_only-s0-*[!g]")  # not the .log
    run = json.loads((folder / "summary.json").read_text())
    assert run["config"]["epochs"] == 0 and run["history"] == [] and run["config"]["imitation_steps"] == 5
    assert seed["success_rate"] == run["imitation_only"]["success_rate"]
    assert row["success_mean_std"] == (seed["success_rate"], 0.0)
    assert 0 < seed["demos_reached"] <= seed["demos"] == 2
    assert row["paper"] is None  # box_push_friction is not a task of the paper
    assert tables.PAPER_IMITATION_ONLY["box_push"] == (0.10, 0.13)
    assert "| box_push_friction |" in out_file(folders, "table_imitation_cpu.md").read_text()


def test_summary_counts_runs_that_reach_success_and_their_median() -> None:
    def record(setting: str, success: list[float], planner: int = 0) -> dict:
        return {
            "task": "t",
            "setting": setting,
            "actions": [100.0 * (i + 1) + planner for i in range(len(success))],
            "success_rate": success,
            "eval_distance_ratio": [1.0 - s for s in success],
        }

    summary = learning.summarise(
        [record("a", [0.0, 1.0], planner=50), record("a", [0.0, 0.5, 1.0]), record("a", [0.2]), record("b", [0.0])]
    )["t"]
    assert summary["a"]["solved"] == 2 and summary["a"]["actions_to_success"] == [250.0, 300.0, None]
    assert summary["a"]["median_actions_to_success"] == 300.0  # the unsolved run counts as infinite
    assert summary["b"]["median_actions_to_success"] is None and summary["b"]["final_success"] == [0.0]
    assert learning.median_or_none([1.0, None]) is None and learning.median_or_none([1.0, 3.0]) == 2.0
    # mean success over training: a run that stopped at 1.0 holds it for the epochs the longest run had
    assert summary["a"]["mean_success_over_training"] == pytest.approx([2 / 3, 0.5, 0.2])


def test_unknown_learning_settings_are_errors(folders: list[str]) -> None:
    with pytest.raises(SystemExit, match="unknown learning settings"):
        main(["fig3", "--values", "demos40", *TINY, *folders])
