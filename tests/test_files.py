"""Write-then-rename helpers: memory-mapped TensorDicts keep their zero-size entries; a folder swap killed at
any point leaves one complete folder."""

from __future__ import annotations

import os
import shutil
import signal
from pathlib import Path

import pytest
import torch
from tensordict import TensorDict

from jacta_warp.files import current_folder, load_tensordict, recover, recover_folder, replace_folder, save_tensordict


def test_save_and_load_keep_zero_size_entries(tmp_path) -> None:
    data = TensorDict(
        {"qpos": torch.randn(4, 3), "act": torch.zeros(4, 0), "nested": {"flags": torch.zeros(4, 0, dtype=torch.bool)}},
        batch_size=[4],
    )
    save_tensordict(data, tmp_path / "saved")
    loaded = load_tensordict(tmp_path / "saved")
    assert set(loaded.keys(True, True)) == set(data.keys(True, True))
    assert loaded["act"].shape == (4, 0) and loaded["nested", "flags"].dtype == torch.bool
    assert torch.equal(loaded["qpos"], data["qpos"])
    assert not list(tmp_path.glob("*.tmp"))


def test_save_replaces_an_older_folder(tmp_path) -> None:
    save_tensordict(TensorDict({"x": torch.ones(2)}, batch_size=[2]), tmp_path / "saved")
    save_tensordict(TensorDict({"y": torch.zeros(3)}, batch_size=[3]), tmp_path / "saved")
    assert set(load_tensordict(tmp_path / "saved").keys()) == {"y"}


def test_a_failed_write_leaves_the_old_folder_and_no_temporary_one(tmp_path) -> None:
    save_tensordict(TensorDict({"x": torch.ones(2)}, batch_size=[2]), tmp_path / "saved")
    with pytest.raises(RuntimeError, match="disk full"), replace_folder(tmp_path / "saved") as tmp:
        tmp.mkdir()
        (tmp / "part").write_text("half")
        raise RuntimeError("disk full")
    assert set(load_tensordict(tmp_path / "saved").keys()) == {"x"}
    assert not list(tmp_path.glob("*.tmp"))


def _killed_while_saving(path, data: TensorDict, point: str) -> None:
    """Save ``data`` to ``path`` in a forked child that SIGKILLs itself at ``point`` of the folder swap:
    ``writing`` (the new folder half written), ``aside`` (the old folder moved aside, the new one not yet
    renamed in) or ``swapped`` (the new folder in place, the old one not yet deleted)."""
    pid = os.fork()
    if pid == 0:  # the child: no cleanup of any kind runs after the kill
        try:
            real_replace, real_rmtree = os.replace, shutil.rmtree

            def replace(src, dst):
                name = Path(dst).name
                if (point == "writing" and name == "empty_entries.json") or (point == "aside" and name == "saved"):
                    os.kill(os.getpid(), signal.SIGKILL)
                real_replace(src, dst)

            def rmtree(target, *args, **kwargs):
                if point == "swapped" and Path(target).name == "saved.old":
                    os.kill(os.getpid(), signal.SIGKILL)
                real_rmtree(target, *args, **kwargs)

            os.replace, shutil.rmtree = replace, rmtree
            save_tensordict(data, path)
        finally:
            os._exit(0)
    _, status = os.waitpid(pid, 0)
    assert os.WIFSIGNALED(status) and os.WTERMSIG(status) == signal.SIGKILL, "the child was not killed at " + point


@pytest.mark.parametrize(("point", "survivor"), [("writing", "old"), ("aside", "new"), ("swapped", "new")])
def test_a_kill_during_a_folder_swap_leaves_one_complete_folder(tmp_path, point: str, survivor: str) -> None:
    old, new = TensorDict({"x": torch.ones(2)}, batch_size=[2]), TensorDict({"y": torch.zeros(3)}, batch_size=[3])
    path = tmp_path / "saved"
    save_tensordict(old, path)
    _killed_while_saving(path, new, point)
    expected = {"old": {"x"}, "new": {"y"}}[survivor]
    readable = current_folder(path)  # a reader without the lock finds a complete folder, changing nothing
    assert readable is not None and set(load_tensordict(readable).keys()) == expected
    recover(path)  # the next writer (or run) finishes the swap
    assert set(load_tensordict(path).keys()) == expected
    assert sorted(p.name for p in tmp_path.iterdir()) == ["saved"]
    save_tensordict(old, path)
    assert set(load_tensordict(path).keys()) == {"x"}


def test_recover_folder_cleans_every_leftover_of_the_named_entries_only(tmp_path) -> None:
    for name, files in {
        "a.old": ["old"],
        "a.tmp": ["new"],
        "b": ["kept"],
        "b.old": ["stale"],
        "c.tmp": ["half"],
        "notes.old": ["the user's"],
    }.items():
        (tmp_path / name).mkdir()
        for f in files:
            (tmp_path / name / f).write_text(f)
    (tmp_path / "summary.json.tmp").write_text("{")
    (tmp_path / "draft.tmp").write_text("the user's")
    recover_folder(tmp_path, {"a", "b", "c", "summary.json"})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a", "b", "draft.tmp", "notes.old"]
    assert [p.name for p in (tmp_path / "a").iterdir()] == ["new"] and [p.name for p in (tmp_path / "b").iterdir()] == [
        "kept"
    ]
    assert [p.name for p in (tmp_path / "notes.old").iterdir()] == ["the user's"], "not renamed to notes"
