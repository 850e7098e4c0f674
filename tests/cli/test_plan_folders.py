"""jacta-plan run folders: a second run into a running one is refused, a finished one is replaced only with
overwrite=true (and wholly), and a bad out= or resume= is one line and exit code 2, leaving no folder."""

from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path

import fault_injection
import pytest

from jacta_warp.cli.plan import main
from jacta_warp.files import load_tensordict

TINY = ["task=box_push_friction", "device=cpu", "n_trees=2", "batch_per_tree=4", "max_nodes=40", "capacity=40"]
TINY += ["render=false", "quiet=true"]


def wait_until_stopped(pid: int, timeout: float = 240) -> None:
    """Until process ``pid`` is stopped (state T: it sent itself SIGSTOP)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] == "T":
            return
        time.sleep(0.05)
    raise TimeoutError(f"process {pid} did not stop")


def test_a_second_run_into_a_running_folder_is_refused(tmp_path: Path, capsys) -> None:
    out = tmp_path / "run"
    first = fault_injection.start("tick=3", "SIGSTOP", "jacta_warp.cli.plan", [*TINY, "seed=0", f"out={out}"])
    try:
        wait_until_stopped(first.pid)  # mid-search, holding the folder
        assert main([*TINY, "seed=1", f"out={out}"]) == 2
        err = capsys.readouterr().err.strip()
        assert err == (
            f"jacta-plan: error: out={out} is in use by jacta-plan (pid {first.pid} on {os.uname().nodename}): "
            "wait for it to end or choose another folder"
        )
        assert main([*TINY, "seed=1", f"out={out}", "overwrite=true"]) == 2, "not even with overwrite=true"
    finally:
        os.kill(first.pid, signal.SIGCONT)
        _, stderr = first.communicate(timeout=300)
    assert first.returncode == 0, stderr[-3000:]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["config"]["seed"] == 0 and not (out / ".lock").exists()


def test_a_finished_run_is_replaced_only_with_overwrite_and_wholly(tmp_path: Path, capsys) -> None:
    out = tmp_path / "run"
    assert main([*TINY, f"out={out}"]) == 0
    run = json.loads((out / "run.json").read_text())
    assert run["outputs"] == ["search", "demos", "progress.png"], "the manifest: what the run wrote (render=false)"
    del run["outputs"]  # a run folder from before manifests: every output name is the old run's
    (out / "run.json").write_text(json.dumps(run))
    (out / "best_path.gif").write_text("rendered by the first run")  # an output the second run does not write
    (out / "user_notes.txt").write_text("mine")
    first = (out / "summary.json").read_text()
    assert main([*TINY, "seed=1", f"out={out}"]) == 2
    assert "holds a finished run: continue it with resume=" in capsys.readouterr().err
    assert main([*TINY, "task=box_push", f"out={out}"]) == 2  # resume= would be refused: not offered
    assert capsys.readouterr().err.strip() == (
        f"jacta-plan: error: out={out} holds a finished run of task box_push_friction, not box_push: replace it "
        "with overwrite=true, or choose another out="
    )
    assert (out / "summary.json").read_text() == first
    assert main([*TINY, "seed=1", f"out={out}", "overwrite=true"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["config"]["seed"] == 1 and summary["run_id"] != json.loads(first)["run_id"]
    names = ["demos", "progress.png", "run.json", "search", "summary.json", "user_notes.txt"]
    assert sorted(p.name for p in out.iterdir()) == names and (out / "user_notes.txt").read_text() == "mine"
    assert json.loads((out / "search" / "search.json").read_text())["config"]["seed"] == 1
    assert load_tensordict(out / "demos").batch_size[0] == summary["demos"]["count"]


def test_a_run_folder_keeps_the_users_files_and_refuses_one_in_place_of_an_output(tmp_path: Path, capsys) -> None:
    """overwrite=true and resume= in place remove only what runs of jacta-plan wrote (run.json's manifest); a file
    of the user's named as an output the run writes is refused, naming it, and nothing is changed."""
    out = tmp_path / "run"
    assert main([*TINY, f"out={out}"]) == 0  # render=false: no best_path.gif
    (out / "user_notes.txt").write_text("mine")
    (out / "demos.old").mkdir()  # a leftover of ours (a demos/ swap killed midway): recovered
    (out / "draft.tmp").write_text("mine too")  # a leftover of no entry of ours
    assert main([*TINY, "seed=1", f"out={out}", "overwrite=true"]) == 0
    assert main([*TINY, "max_nodes=60", "capacity=60", f"resume={out}"]) == 2  # the capacity is fixed
    assert main([*TINY, "max_nodes=40", f"resume={out}"]) == 0
    assert (out / "user_notes.txt").read_text() == "mine" and (out / "draft.tmp").read_text() == "mine too"
    assert not (out / "demos.old").exists()
    capsys.readouterr()
    (out / "best_path.gif").write_text("the user's own rendering")
    before = {p.relative_to(out): p.stat().st_mtime_ns for p in out.rglob("*")}
    for args in (["overwrite=true", f"out={out}"], [f"resume={out}"], [f"resume={out}", "render=true"]):
        assert main([*TINY, *args]) == 2
        err = capsys.readouterr().err.strip()
        assert err == (
            f"jacta-plan: error: out={out}: best_path.gif was not written by jacta-plan (the manifest in "
            f"{out / 'run.json'} does not list it), and jacta-plan writes best_path.gif there; nothing was changed: "
            "move it out of the folder, or choose another out="
        )
    assert {p.relative_to(out): p.stat().st_mtime_ns for p in out.rglob("*")} == before


def test_resume_into_a_new_folder_leaves_the_source_as_it_was(tmp_path: Path) -> None:
    source, out = tmp_path / "source", tmp_path / "more"
    assert main([*TINY, "capacity=80", f"out={source}"]) == 0
    before = {p.relative_to(source): p.stat().st_mtime_ns for p in source.rglob("*")}
    resume = ["task=box_push_friction", "render=false", "quiet=true", f"resume={source}", f"out={out}"]
    assert main([*resume, "n_trees=3"]) == 2  # the layout cannot change
    assert not out.exists()
    assert main([*resume, "max_nodes=60"]) == 0  # the rest of the configuration (capacity 80) is the source's
    assert {p.relative_to(source): p.stat().st_mtime_ns for p in source.rglob("*")} == before
    assert max(json.loads((out / "summary.json").read_text())["nodes"]) >= 60


def bad_input(tmp_path: Path, case: str) -> tuple[list[str], str]:
    """Arguments of one bad ``out=``/``resume=`` case and the error line it must give."""
    if case == "out is a file":
        (tmp_path / "file").write_text("x")
        return [f"out={tmp_path / 'file'}"], f"out={tmp_path / 'file'} is a file, not a folder: choose a folder"
    if case == "out under a file":
        (tmp_path / "file").write_text("x")
        out = tmp_path / "file" / "run"
        return [f"out={out}"], f"out={out}: cannot create the folder (Not a directory)"
    if case == "out not a run folder":
        (tmp_path / "mine").mkdir()
        (tmp_path / "mine" / "notes.txt").write_text("x")
        out = tmp_path / "mine"
        return [f"out={out}", "overwrite=true"], f"out={out} is not empty and not a jacta-plan run folder"
    if case == "resume missing":
        return [f"resume={tmp_path / 'nope'}", f"out={tmp_path / 'new'}"], f"resume={tmp_path / 'nope'}: no such folder"
    if case == "resume without a snapshot":
        (tmp_path / "empty").mkdir()
        return [f"resume={tmp_path / 'empty'}", f"out={tmp_path / 'new'}"], "holds no search snapshot"
    if case == "resume with corrupt metadata":
        (tmp_path / "bad" / "search").mkdir(parents=True)
        (tmp_path / "bad" / "search" / "search.json").write_bytes(b"\xff\x00")
        return [
            f"resume={tmp_path / 'bad'}",
            f"out={tmp_path / 'new'}",
        ], f"{tmp_path / 'bad'}/search/search.json: corrupt JSON"
    assert case == "overwrite not a boolean"
    return [f"out={tmp_path / 'new'}", "overwrite=yes please"], "overwrite: expected true or false, got 'yes please'"


@pytest.mark.parametrize(
    "case",
    [
        "out is a file",
        "out under a file",
        "out not a run folder",
        "resume missing",
        "resume without a snapshot",
        "resume with corrupt metadata",
        "overwrite not a boolean",
    ],
)
def test_bad_folders_are_one_line_errors_and_leave_nothing(tmp_path: Path, capsys, case: str) -> None:
    args, message = bad_input(tmp_path, case)
    before = sorted(str(p) for p in tmp_path.rglob("*"))
    assert main([*TINY, *args]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and message in err and "Traceback" not in err, err
    assert sorted(str(p) for p in tmp_path.rglob("*")) == before, "nothing was created or changed"
