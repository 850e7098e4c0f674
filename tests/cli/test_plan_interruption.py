"""jacta-plan stopped by SIGINT, SIGTERM or SIGKILL at several points (SIGKILL and a Ctrl-C in a child
process): what is on disk is always a complete snapshot, and ``resume=`` continues it to exactly the
uninterrupted run."""

from __future__ import annotations

import json
import os
import signal
from pathlib import Path

import fault_injection
import pytest
import torch

from jacta_warp.cli.plan import PLAN_RUN, main
from jacta_warp.files import load_tensordict
from jacta_warp.planner.demos import load_demos
from jacta_warp.planner.search import Search
from jacta_warp.run_folder import folder_state

TINY = ["task=box_push_friction", "device=cpu", "n_trees=2", "batch_per_tree=4", "max_nodes=80", "capacity=80"]
QUIET = ["render=false", "quiet=true"]
TINY += QUIET
PLAN = "jacta_warp.cli.plan"


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("plan") / "uninterrupted"
    assert main([*TINY, f"out={out}"]) == 0
    return out


def assert_same_search(a: Path, b: Path) -> None:
    """Two run folders hold the same search, bit for bit (tree, search and random state, in-flight worlds)."""
    for part in ("tree", "state", "sim"):
        x, y = load_tensordict(a / "search" / part), load_tensordict(b / "search" / part)
        assert set(x.keys(True, True)) == set(y.keys(True, True))
        for key in x.keys(True, True):
            assert torch.equal(x[key], y[key]), (part, key)
    meta_a, meta_b = (json.loads((f / "search" / "search.json").read_text()) for f in (a, b))
    assert meta_a["ticks"] == meta_b["ticks"] and meta_a["goal_log"] == meta_b["goal_log"]
    assert [h[2:] for h in meta_a["history"]] == [h[2:] for h in meta_b["history"]]  # all but the seconds


def assert_finished_like(run: Path, reference: Path) -> None:
    assert_same_search(run, reference)
    summary = json.loads((run / "summary.json").read_text())
    assert summary["run_id"] == json.loads((run / "run.json").read_text())["run_id"]
    assert folder_state(run, PLAN_RUN) == "finished"
    reference_demos, demos = load_demos(reference / "demos"), load_demos(run / "demos")
    for key in reference_demos.keys(True, True):
        assert torch.equal(demos[key], reference_demos[key]), key
    assert not list(run.glob("*.tmp")) and not list(run.glob("*.old")) and not (run / ".lock").exists()


def saved_ticks(run: Path) -> int:
    return json.loads((run / "search" / "search.json").read_text())["ticks"]


def assert_stopped_at_tick_5(out: Path, stderr: str) -> None:
    last = stderr.strip().splitlines()[-1]
    assert last == (
        f"jacta-plan: interrupted; search saved at tick 5 in {out / 'search'}; "
        f"continue with: jacta-plan task=box_push_friction resume={out}"
    )
    assert "Traceback" not in stderr
    assert saved_ticks(out) == 5 and not (out / "summary.json").exists() and not (out / "demos").exists()
    assert folder_state(out, PLAN_RUN) == "unfinished"


def test_ctrl_c_saves_the_search_and_resume_continues_exactly(tmp_path: Path, uninterrupted) -> None:
    out = tmp_path / "run"
    done = fault_injection.run("tick=5", "SIGINT", PLAN, [*TINY, f"out={out}"])
    assert done.returncode == 130, done.stderr[-3000:]
    assert_stopped_at_tick_5(out, done.stderr)
    assert main(["task=box_push_friction", f"resume={out}", *QUIET]) == 0  # the printed command (saved configuration)
    assert_finished_like(out, uninterrupted)


def test_sigterm_stops_like_ctrl_c(tmp_path: Path, uninterrupted, monkeypatch, capsys) -> None:
    """In this process (the signal path is the one a child takes, see the test above)."""
    out, tick = tmp_path / "run", Search.tick

    def tick_then_terminate(search: Search) -> None:
        tick(search)
        if search.ticks == 5:
            os.kill(os.getpid(), signal.SIGTERM)

    monkeypatch.setattr(Search, "tick", tick_then_terminate)
    assert main([*TINY, f"out={out}"]) == 130
    assert_stopped_at_tick_5(out, capsys.readouterr().err)
    monkeypatch.undo()
    assert main(["task=box_push_friction", f"resume={out}", *QUIET]) == 0
    assert_finished_like(out, uninterrupted)


def test_sigkill_loses_only_the_ticks_since_the_last_periodic_snapshot(tmp_path: Path, uninterrupted, capsys) -> None:
    out = tmp_path / "run"
    done = fault_injection.run("tick=7", "SIGKILL", PLAN, [*TINY, "checkpoint_seconds=0", f"out={out}"])
    assert done.returncode == -9
    assert saved_ticks(out) == 6, "checkpoint_seconds=0 saves after every tick"
    assert main([*TINY, f"out={out}"]) == 2  # not taken for a finished run, nor silently replaced
    assert "holds an unfinished (interrupted) run: continue it with resume=" in capsys.readouterr().err
    assert main(["task=box_push_friction", f"resume={out}", *QUIET]) == 0
    assert_finished_like(out, uninterrupted)


def test_sigkill_during_a_snapshot_swap_is_recovered_on_resume(tmp_path: Path, uninterrupted) -> None:
    out = tmp_path / "run"
    done = fault_injection.run("swap=search:3", "SIGKILL", PLAN, [*TINY, "checkpoint_seconds=0", f"out={out}"])
    assert done.returncode == -9
    assert not (out / "search").exists() and (out / "search.old").is_dir() and (out / "search.tmp").is_dir()
    assert main(["task=box_push_friction", f"resume={out}", *QUIET]) == 0
    assert_finished_like(out, uninterrupted)


def test_sigkill_before_the_summary_leaves_an_unfinished_run(tmp_path: Path, uninterrupted) -> None:
    out = tmp_path / "run"
    done = fault_injection.run("write=summary.json", "SIGKILL", PLAN, [*TINY, f"out={out}"])
    assert done.returncode == -9
    assert (out / "demos").is_dir() and not (out / "summary.json").exists()
    assert folder_state(out, PLAN_RUN) == "unfinished"
    assert (
        main(["task=box_push_friction", f"resume={out}", *QUIET]) == 0
    )  # the search is complete: demos and summary follow
    assert_finished_like(out, uninterrupted)


def test_ctrl_c_before_the_search_starts_leaves_no_folder(tmp_path: Path, monkeypatch, capsys, ctrl_c) -> None:
    out, setup = tmp_path / "run", Search._setup

    def interrupted_setup(search: Search, *args) -> None:
        os.kill(os.getpid(), signal.SIGINT)  # Ctrl-C while the simulator is built
        setup(search, *args)

    monkeypatch.setattr(Search, "_setup", interrupted_setup)
    assert main([*TINY, f"out={out}"]) == 130
    assert capsys.readouterr().err.strip().splitlines()[-1] == (
        "jacta-plan: interrupted before the first search snapshot; nothing to continue"
    )
    assert not out.exists()
