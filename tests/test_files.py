"""Write-then-rename helpers: memory-mapped TensorDicts keep their zero-size entries."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from jacta_warp.files import load_tensordict, replace_folder, save_tensordict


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
