"""Reading memory-mapped TensorDicts never writes to them; truncated, foreign or corrupt files name themselves."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from tensordict import TensorDict

from jacta_warp.files import DataFileError, load_tensordict, read_json, save_tensordict


@pytest.fixture
def saved(tmp_path: Path) -> Path:
    data = TensorDict(
        {"qpos": torch.arange(1000.0).reshape(100, 10), "act": torch.zeros(100, 0), "next": {"flag": torch.ones(100)}},
        batch_size=[100],
    )
    save_tensordict(data, tmp_path / "saved")
    return tmp_path / "saved"


def test_a_truncated_file_is_refused_and_left_as_it_was(saved: Path) -> None:
    """tensordict maps a file shared at its recorded size: a short file grew to full size, zero-filled, on read."""
    file = saved / "qpos.memmap"
    with file.open("r+b") as f:
        f.truncate(400)
    with pytest.raises(
        DataFileError, match=r"qpos\.memmap: holds 400 bytes, but .*meta\.json records float32 \[100, 10\]"
    ):
        load_tensordict(saved)
    assert file.stat().st_size == 400


def test_a_longer_file_in_a_nested_folder_is_refused(saved: Path) -> None:
    with (saved / "next" / "flag.memmap").open("ab") as f:
        f.write(b"\0" * 8)
    with pytest.raises(DataFileError, match=r"next/flag\.memmap: holds 408 bytes"):
        load_tensordict(saved)


def test_the_loaded_data_is_a_private_copy(saved: Path) -> None:
    loaded = load_tensordict(saved)
    loaded["qpos"].fill_(-1.0)
    assert torch.equal(load_tensordict(saved)["qpos"], torch.arange(1000.0).reshape(100, 10))


@pytest.mark.parametrize("name", ["meta.json", "empty_entries.json"])
def test_corrupt_metadata_names_the_file(saved: Path, name: str) -> None:
    (saved / name).write_bytes(b"\xff\xfe{not json")
    with pytest.raises(DataFileError, match=rf"saved/{name}: corrupt JSON"):
        load_tensordict(saved)


def test_malformed_empty_entries_and_missing_folders_name_the_path(saved: Path) -> None:
    (saved / "empty_entries.json").write_text('[{"key": ["act"], "shape": [100, 3], "dtype": "float32"}]')
    with pytest.raises(DataFileError, match=r"empty_entries\.json: entry 0"):
        load_tensordict(saved)
    with pytest.raises(DataFileError, match=r"nothing: missing"):
        load_tensordict(saved.parent / "nothing")
    with pytest.raises(DataFileError, match=r"absent\.json: missing"):
        read_json(saved / "absent.json")
