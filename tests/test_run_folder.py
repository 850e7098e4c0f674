"""Run folders: one writer at a time, the overwrite rule, the manifest of what a run may remove, summary.json as the
commit marker."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from jacta_warp.run_folder import RunFolder, RunFolderError, RunKind, folder_state

KIND = RunKind("jacta-test", outputs=("results", "plot.png", "extra.png"))


def finished_run(path: Path) -> RunFolder:
    """A run of KIND in ``path`` that wrote results/ and plot.png (not extra.png) and committed; returned closed."""
    with RunFolder.open(path, KIND) as folder:
        folder.begin(["a=1"])
        (path / "results").mkdir()
        (path / "results" / "data").write_text("old")
        (path / "plot.png").write_text("old")
        folder.commit({"value": 1})
    return folder


def test_a_locked_folder_is_refused_naming_its_holder(tmp_path: Path) -> None:
    with RunFolder.open(tmp_path / "run", KIND):
        with pytest.raises(RunFolderError, match=rf"is in use by jacta-test \(pid {os.getpid()} on "):
            RunFolder.open(tmp_path / "run", KIND)
        with pytest.raises(RunFolderError, match=r"resume=.* is in use"):
            RunFolder.open_source(tmp_path / "run", KIND)
    with RunFolder.open(tmp_path / "run", KIND):  # released with the first
        pass


def test_the_summary_commits_a_run_and_only_its_own_run(tmp_path: Path) -> None:
    path = tmp_path / "run"
    assert folder_state(path, KIND) == "new"
    with RunFolder.open(path, KIND) as folder:
        run_id = folder.begin(["a=1"])
        assert folder_state(path, KIND) == "new", "a run that wrote nothing yet leaves nothing to keep"
        (path / "results").mkdir()
        assert folder_state(path, KIND) == "unfinished"
        written = folder.commit({"value": 1})
    assert written == {"run_id": run_id, "value": 1} == json.loads((path / "summary.json").read_text())
    assert json.loads((path / "run.json").read_text())["run_id"] == run_id
    assert folder_state(path, KIND) == "finished"
    assert not (path / ".lock").exists()
    summary = json.loads((path / "summary.json").read_text())
    (path / "summary.json").write_text(json.dumps({**summary, "run_id": "another run"}))
    assert folder_state(path, KIND) == "unfinished", "a summary of another run does not finish this one"
    (path / "run.json").unlink()
    assert folder_state(path, KIND) == "finished", "a folder from before run ids: its summary marks it finished"


def test_a_run_folder_is_refused_unless_overwritten_and_nothing_of_it_survives(tmp_path: Path) -> None:
    path = tmp_path / "run"
    finished_run(path)  # plot.png: an output the next run will not write
    before = sorted(p.name for p in path.iterdir())
    with pytest.raises(RunFolderError, match=r"holds a finished run: continue it with resume=.*overwrite=true"):
        RunFolder.open(path, KIND)
    assert sorted(p.name for p in path.iterdir()) == before, "a refused run changes nothing"
    with RunFolder.open(path, KIND, overwrite=True) as folder:
        assert (path / "summary.json").exists(), "nothing is removed before the run's work begins"
        folder.begin(["a=2"])
        assert sorted(p.name for p in path.iterdir()) == [".lock", "run.json"]
        (path / "results").mkdir()  # then the new run is killed before its summary
    with pytest.raises(RunFolderError, match="holds an unfinished"):
        RunFolder.open(path, KIND)


def test_a_continued_run_keeps_what_it_reads_on(tmp_path: Path) -> None:
    path = tmp_path / "run"
    finished_run(path)  # plot.png is redone
    with RunFolder.open(path, KIND, resuming=True) as folder:
        folder.begin(["a=1"], keep=("results",))
        assert sorted(p.name for p in path.iterdir()) == [".lock", "results", "run.json"]
    with pytest.raises(RunFolderError, match="would discard the run that resume= continues"):
        RunFolder.open(path, KIND, resuming=True, overwrite=True)


@pytest.mark.parametrize("case", ["file", "under a file", "foreign", "another command", "corrupt run.json"])
def test_folders_that_are_not_ours_are_refused(tmp_path: Path, case: str) -> None:
    path = tmp_path / "out"
    if case == "file":
        path.write_text("x")
        message = "is a file, not a folder"
    elif case == "under a file":
        (tmp_path / "file").write_text("x")
        path = tmp_path / "file" / "out"
        message = "cannot create the folder"
    elif case == "foreign":
        path.mkdir()
        (path / "thesis.tex").write_text("x")
        message = "not empty and not a jacta-test run folder"
    elif case == "corrupt run.json":
        finished_run(path)
        (path / "run.json").write_text('{"program": "jacta-te')
        message = r"its run.json is not readable JSON, .* nothing was changed: remove .*run.json to reuse"
    else:
        with RunFolder.open(path, RunKind("jacta-other", outputs=())) as other:
            other.begin([])
            (path / "results").mkdir()
        message = "not empty and not a jacta-test run folder"
    for overwrite in (False, True):
        with pytest.raises(RunFolderError, match=message):
            RunFolder.open(path, KIND, overwrite=overwrite)
    if case == "foreign":
        assert [p.name for p in path.iterdir()] == ["thesis.tex"]
    if case == "corrupt run.json":
        assert (path / "results" / "data").read_text() == "old"


def test_a_run_that_did_no_work_leaves_no_folder(tmp_path: Path) -> None:
    path = tmp_path / "new" / "run"
    with pytest.raises(RuntimeError, match="setup failed"), RunFolder.open(path, KIND):
        raise RuntimeError("setup failed")
    assert not path.exists()
    with RunFolder.open(path, KIND) as folder:  # interrupted after it began, before it wrote anything
        folder.begin([])
    assert not path.exists()
    path.mkdir()  # a folder the user made stays, as it was
    with RunFolder.open(path, KIND) as folder:
        folder.begin([])
    assert path.is_dir() and not list(path.iterdir())


USER_FILES = ("notes.txt", "notes.tmp", "results.txt", "deploy/dry_run_1/summary.json")
"""Entries a user (or jacta-deploy-spot, under deploy/) put into a run folder; notes.tmp is no leftover of ours."""


def put_user_files(path: Path) -> None:
    for name in USER_FILES:
        (path / name).parent.mkdir(parents=True, exist_ok=True)
        (path / name).write_text(f"the user's {name}")


def user_files_intact(path: Path) -> bool:
    return all((path / name).read_text() == f"the user's {name}" for name in USER_FILES)


def test_a_run_removes_only_what_runs_of_its_command_wrote(tmp_path: Path) -> None:
    path = tmp_path / "run"
    finished_run(path)
    assert json.loads((path / "run.json").read_text())["outputs"] == ["results", "plot.png"], "what is on disk"
    put_user_files(path)
    (path / "results.old").mkdir()  # a leftover of ours: a swap of results/ killed before its end
    with RunFolder.open(path, KIND, overwrite=True) as folder:
        assert not (path / "results.old").exists() and user_files_intact(path)
        folder.begin(["a=2"])
        assert user_files_intact(path) and not (path / "results").exists() and not (path / "plot.png").exists()
        (path / "results").mkdir()
        folder.commit({"value": 2})
    with RunFolder.open(path, KIND, resuming=True) as folder:
        folder.begin(["a=2"], keep=("results",))
    assert user_files_intact(path) and (path / "results").is_dir()


@pytest.mark.parametrize("name", ["extra.png", "extra.png.tmp"])
def test_an_entry_named_as_an_output_that_no_run_wrote_is_refused(tmp_path: Path, name: str) -> None:
    path = tmp_path / "run"
    finished_run(path)  # its manifest lists results/ and plot.png, which it wrote, not extra.png
    (path / name).write_text("the user's")
    before = sorted(p.name for p in path.iterdir())
    for flag in ({}, {"overwrite": True}, {"resuming": True}):
        with pytest.raises(RunFolderError, match=rf"{name} was not written by jacta-test .* move it out of the folder"):
            RunFolder.open(path, KIND, **flag)
    assert sorted(p.name for p in path.iterdir()) == before and (path / name).read_text() == "the user's"


def test_a_folder_from_before_manifests_gives_up_only_the_outputs_of_its_command(tmp_path: Path) -> None:
    path = tmp_path / "run"
    finished_run(path)
    run = json.loads((path / "run.json").read_text())
    del run["outputs"]
    (path / "run.json").write_text(json.dumps(run))
    (path / "extra.png").write_text("an output of the command: the old run's")
    put_user_files(path)
    with RunFolder.open(path, KIND, overwrite=True) as folder:
        folder.begin(["a=2"])
    assert not (path / "extra.png").exists() and not (path / "results").exists() and user_files_intact(path)


@pytest.mark.parametrize("outputs", [["../elsewhere"], "results", [".."], [""], [1]])
def test_a_manifest_that_names_no_entry_of_the_folder_is_refused(tmp_path: Path, outputs) -> None:
    path = tmp_path / "run"
    finished_run(path)
    (tmp_path / "elsewhere").write_text("x")
    run = json.loads((path / "run.json").read_text())
    (path / "run.json").write_text(json.dumps({**run, "outputs": outputs}))
    with pytest.raises(RunFolderError, match=r"the outputs of its run\.json are not a list of entry names"):
        RunFolder.open(path, KIND, overwrite=True)
    assert (tmp_path / "elsewhere").read_text() == "x" and (path / "results" / "data").read_text() == "old"


def test_a_failed_run_beside_the_users_files_leaves_a_folder_that_counts_as_new(tmp_path: Path) -> None:
    path = tmp_path / "run"
    finished_run(path)
    put_user_files(path)
    with pytest.raises(RuntimeError, match="setup failed"), RunFolder.open(path, KIND, overwrite=True) as folder:
        folder.begin(["a=2"])  # removes the old run's outputs, then fails before writing any
        raise RuntimeError("setup failed")
    assert folder_state(path, KIND) == "new" and user_files_intact(path)
    with RunFolder.open(path, KIND) as folder:  # no overwrite=true needed: nothing of a run is left to lose
        folder.begin(["a=3"])
        (path / "results").mkdir()
        folder.commit({"value": 3})
    assert folder_state(path, KIND) == "finished" and user_files_intact(path)
