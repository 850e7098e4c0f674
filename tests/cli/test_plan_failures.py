"""jacta-plan says so when a search has no usable result: exit 1 when every node is invalid or every reward
non-finite, and a last line when a run produced no demonstrations."""

from __future__ import annotations

import contextlib
import errno
import io
import os
import shutil
from pathlib import Path

import pytest
import yaml

from jacta_warp.cli.plan import check_nodes, main
from jacta_warp.errors import RunFailed
from jacta_warp.planner.search import Search
from jacta_warp.task import envs_dir

SMALL = ["device=cpu", "n_trees=2", "batch_per_tree=4", "max_nodes=40", "capacity=40", "render=false", "quiet=true"]


def test_a_search_whose_every_node_is_invalid_exits_1(tmp_path: Path, monkeypatch, capsys) -> None:
    folder = tmp_path / "envs" / "box_push"
    shutil.copytree(envs_dir() / "box_push", folder)
    spec = yaml.safe_load((folder / "task.yaml").read_text())
    spec["sanity"]["max_abs_qvel"] = 1e-6  # the start is at rest; every world that moves leaves the bounds
    (folder / "task.yaml").write_text(yaml.safe_dump(spec))
    monkeypatch.setenv("JACTA_ENVS", str(tmp_path / "envs"))
    assert main(["task=box_push", *SMALL, f"out={tmp_path / 'run'}"]) == 1
    err = capsys.readouterr().err
    assert "jacta-plan: failed: every one of the" in err and "nodes the search added is invalid" in err
    assert not (tmp_path / "run" / "summary.json").exists()


def test_every_reward_non_finite_is_a_failure() -> None:
    with pytest.raises(RunFailed, match=r"every one of the 12 valid nodes has a non-finite reward"):
        check_nodes(added=20, valid=12, finite=0)
    check_nodes(added=0, valid=0, finite=0)  # nothing added (a node budget of 1) is no failure
    check_nodes(added=20, valid=12, finite=1)


def test_a_run_without_demonstrations_says_so_on_its_last_line(tmp_path: Path, capsys) -> None:
    budget = [a for a in SMALL if not a.startswith(("max_nodes=", "capacity="))] + ["max_nodes=1", "capacity=1"]
    args = ["task=box_push", *budget, f"out={tmp_path / 'run'}"]
    assert main(args) == 0
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert last.startswith("jacta-plan: box_push: no demonstrations:")


def test_a_disk_that_fails_a_snapshot_is_one_line_and_leaves_nothing_half_written(
    tmp_path: Path, monkeypatch, capsys
) -> None:
    """A full disk or a read-only search/ mid-run was a PermissionError/OSError traceback."""

    def full(path, tensors, meta) -> None:
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr(Search, "write", staticmethod(full))
    out = tmp_path / "run"
    assert main(["task=box_push", *SMALL, "checkpoint_seconds=0", f"out={out}"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("jacta-plan: failed: cannot write or read: [Errno 28] No space left")
    assert "run/search" in err[0] and not (out / "summary.json").exists()
    assert not [p for p in out.rglob("*") if p.name.endswith((".tmp", ".old"))]


@contextlib.contextmanager
def turns_read_only_at_a_swap(folder: Path, monkeypatch: pytest.MonkeyPatch):
    """From the first swap of an existing ``folder/search`` on, no entry directly in ``folder`` can be created,
    renamed or removed (as after ``chmod a-w folder`` for a user other than root, which the tests run as), while
    files inside its subfolders still can. Yields a function that makes the folder writable again."""
    state = {"read_only": False}

    def in_folder(path) -> bool:
        return isinstance(path, str | os.PathLike) and Path(os.path.abspath(path)).parent == folder

    def guard(*paths) -> None:
        if state["read_only"] and any(in_folder(p) for p in paths):
            raise PermissionError(errno.EACCES, "Permission denied", *(str(p) for p in paths[:1]))

    replace, mkdir, rmdir, unlink, io_open = os.replace, os.mkdir, os.rmdir, os.unlink, io.open

    def replace_guarded(src, dst, **kwargs):
        if Path(dst) == folder / "search.old":
            state["read_only"] = True
        if state["read_only"] and (in_folder(src) or in_folder(dst)):
            raise PermissionError(errno.EACCES, "Permission denied", str(src), None, str(dst))
        return replace(src, dst, **kwargs)

    def mkdir_guarded(path, *args, **kwargs):
        guard(path)
        return mkdir(path, *args, **kwargs)

    def rmdir_guarded(path, *args, **kwargs):
        if kwargs.get("dir_fd") is None:
            guard(path)
        return rmdir(path, *args, **kwargs)

    def unlink_guarded(path, *args, **kwargs):
        if kwargs.get("dir_fd") is None:
            guard(path)
        return unlink(path, *args, **kwargs)

    def open_guarded(file, mode="r", *args, **kwargs):
        if any(flag in mode for flag in "wax+"):
            guard(file)
        return io_open(file, mode, *args, **kwargs)

    for name, function in (("replace", replace_guarded), ("mkdir", mkdir_guarded), ("rmdir", rmdir_guarded)):
        monkeypatch.setattr(os, name, function)
    monkeypatch.setattr(os, "unlink", unlink_guarded)
    monkeypatch.setattr(io, "open", open_guarded)

    def writable_again() -> None:
        state["read_only"] = False
        monkeypatch.undo()

    yield writable_again


def test_a_folder_turned_read_only_mid_run_names_the_write_that_failed(tmp_path: Path, monkeypatch, capsys) -> None:
    """The error named .lock (the cleanup's failure replaced the snapshot's) and left search.tmp behind."""
    out = tmp_path / "run"
    with turns_read_only_at_a_swap(out, monkeypatch) as writable_again:
        assert main(["task=box_push", *SMALL, "checkpoint_seconds=0", f"out={out}"]) == 1
        writable_again()
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        f"jacta-plan: failed: cannot write or read: [Errno 13] Permission denied: '{out / 'search'}' -> "
        f"'{out / 'search.old'}'"
    ]
    assert (out / "search.tmp").exists(), "the read-only folder kept it"
    assert main(["task=box_push", "render=false", "quiet=true", f"resume={out}"]) == 0  # writable again
    assert not [p for p in out.iterdir() if p.name.endswith((".tmp", ".old"))] and (out / "summary.json").is_file()
