"""Write-then-rename helpers, so an interrupted run never leaves a half-written file behind, and readers
that never write: a missing, truncated, corrupt or foreign file is a ``DataFileError`` naming it.

A file is written as ``<name>.tmp`` and renamed over ``<name>``. A folder is written as ``<name>.tmp``
and swapped in without a moment in which neither the old nor the new folder is complete: the old one
is renamed to ``<name>.old``, the new one renamed in, then the old one deleted. ``recover`` finishes
a swap that a kill interrupted. These guard against killed processes, not power loss (nothing is
fsynced).
"""

from __future__ import annotations

import contextlib
import inspect
import json
import math
import os
import shutil
from collections.abc import Callable, Collection, Iterator
from pathlib import Path
from typing import Any

import torch
from tensordict import TensorDict, TensorDictBase

_READ_ONLY = {"mode": "r"} if "mode" in inspect.signature(TensorDict.load_memmap).parameters else {}
"""tensordict >= 0.15 maps files copy-on-write on request; older versions map them shared (see load_tensordict)."""


class DataFileError(ValueError):
    """A file or folder on disk that is missing, unreadable, corrupt, or does not match what it should hold."""

    def __init__(self, path: Path | str, message: str):
        self.path = Path(path)
        super().__init__(f"{path}: {message}")


def read_json(path: Path) -> Any:
    """The JSON document in ``path``; a missing, unreadable or malformed file is a ``DataFileError`` naming it."""
    path = Path(path)
    try:
        return json.loads(path.read_bytes().decode("utf-8"))
    except FileNotFoundError as err:
        raise DataFileError(path, "missing") from err
    except OSError as err:
        raise DataFileError(path, f"cannot read ({err.strerror})") from err
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise DataFileError(path, f"corrupt JSON ({err})") from err


TMP_SUFFIX = ".tmp"
"""A file or folder being written; never complete until renamed."""
OLD_SUFFIX = ".old"
"""A replaced folder moved aside during a swap; its replacement ``<name>.tmp`` is complete."""


def temporary(path: Path) -> Path:
    return path.with_name(path.name + TMP_SUFFIX)


def _aside(path: Path) -> Path:
    return path.with_name(path.name + OLD_SUFFIX)


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    elif path.exists() or path.is_symlink():
        path.unlink()


def write_file(path: Path, write: Callable[[Path], object]) -> None:
    """``write(tmp)`` writes the file's content to ``tmp`` (``<path>.tmp``), which is then renamed over ``path``.
    If anything fails, the temporary file is removed where the folder still allows it (a folder turned read-only
    keeps it for the next run's ``recover``) and the error that failed the write is the one raised."""
    path = Path(path)
    tmp = temporary(path)
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
        raise


def write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder."""
    write_file(path, lambda tmp: tmp.write_text(text))


def write_json(path: Path, data: Any) -> None:
    write_text(path, json.dumps(data, indent=1))


def save_figure(fig, path: Path, dpi: int = 120) -> None:
    """Save a matplotlib figure (format from the suffix) through a temporary file and close it."""
    import matplotlib.pyplot as plt

    try:
        write_file(path, lambda tmp: fig.savefig(tmp, dpi=dpi, format=Path(path).suffix.lstrip(".") or None))
    finally:
        plt.close(fig)


def recover(path: Path) -> None:
    """Leave ``path`` as a complete folder (or absent) after a kill during ``replace_folder``: a swap
    that had moved the old folder aside is finished (the new folder is complete by then), an old folder
    left after the swap is deleted, and a half-written ``<path>.tmp`` is removed."""
    path = Path(path)
    old, tmp = _aside(path), temporary(path)
    if old.exists():
        if not path.exists() and tmp.exists():
            os.replace(tmp, path)
        elif not path.exists():
            os.replace(old, path)  # cannot happen with replace_folder; keep the only complete copy
        if old.exists():
            shutil.rmtree(old)
    if tmp.exists() or tmp.is_symlink():
        _remove(tmp)


def current_folder(path: Path) -> Path | None:
    """Where the complete folder ``path`` is, without changing anything (for a reader that holds no
    lock): ``path`` itself, or during an interrupted swap its complete replacement or predecessor;
    None if there is none."""
    path = Path(path)
    old, tmp = _aside(path), temporary(path)
    if path.is_dir():
        return path
    if old.is_dir():
        return tmp if tmp.is_dir() else old
    return None


def leftover_of(name: str) -> str | None:
    """The entry that ``name`` is a leftover of (``<entry>.tmp`` or ``<entry>.old``), else None."""
    for suffix in (OLD_SUFFIX, TMP_SUFFIX):
        if name.endswith(suffix) and len(name) > len(suffix):
            return name.removesuffix(suffix)
    return None


def recover_folder(folder: Path, names: Collection[str]) -> None:
    """``recover`` the entries ``names`` of ``folder`` (their ``*.tmp`` and ``*.old`` left mid-write or mid-swap);
    leftovers of other entries are not touched."""
    folder = Path(folder)
    if not folder.is_dir():
        return
    for name in sorted({leftover_of(entry.name) for entry in folder.iterdir()} & set(names)):
        recover(folder / name)


@contextlib.contextmanager
def replace_folder(path: Path) -> Iterator[Path]:
    """Yield the (absent) temporary folder ``<path>.tmp`` to fill; afterwards it replaces ``path``
    atomically (see the module docstring). If the body raises, the temporary folder is removed and
    ``path`` is left as it was."""
    path = Path(path)
    tmp, old = temporary(path), _aside(path)
    recover(path)
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    try:
        if path.exists():
            os.replace(path, old)
        os.replace(tmp, path)
    except BaseException:  # an exception (not a kill) between the renames: finish the swap now, if the folder lets
        with contextlib.suppress(OSError):  # us (else the next writer's recover does), and raise what failed
            recover(path)
        raise
    shutil.rmtree(old, ignore_errors=True)


_EMPTY_ENTRIES = "empty_entries.json"


def save_tensordict(data: TensorDictBase, path: Path, documents: dict[str, Any] | None = None) -> None:
    """Memory-map ``data`` under ``path`` (temporary folder, then rename), with ``documents`` (file name ->
    JSON-able value) written beside it inside the same rename.

    Zero-size entries (``act`` [N, 0] of a model without actuator state) are listed in a small JSON
    file instead: tensordict 0.13 silently drops them from a memmap, 0.15 keeps them.
    """
    empty = {key: value for key, value in data.items(include_nested=True, leaves_only=True) if value.numel() == 0}
    listed = [{"key": _key_parts(k), "shape": list(v.shape), "dtype": str(v.dtype)} for k, v in empty.items()]
    with replace_folder(path) as tmp:
        data.exclude(*empty).memmap(tmp)
        write_json(tmp / _EMPTY_ENTRIES, listed)
        for name, document in (documents or {}).items():
            write_json(tmp / name, document)


def load_tensordict(path: Path) -> TensorDict:
    """Read a folder written by ``save_tensordict`` into memory, zero-size entries included, never writing to it.

    Every file's size is checked against the folder's metadata (``meta.json``) before it is mapped: tensordict
    would otherwise grow a truncated file to its recorded size, zero-filled, and read the zeros as data.
    """
    path = Path(path)
    if not path.is_dir():
        raise DataFileError(path, "missing (expected a folder written by save_tensordict)")
    if not (path / "meta.json").is_file():
        raise DataFileError(path, "holds no meta.json: not a memory-mapped TensorDict folder")
    _check_memmap_files(path)
    try:
        mapped = TensorDict.load_memmap(path, **_READ_ONLY)
    except (RuntimeError, ValueError, KeyError, TypeError, OSError) as err:
        raise DataFileError(path, f"cannot read the memory-mapped TensorDict ({err})") from err
    data = mapped.apply(lambda x: x.clone())  # in memory: nothing written later can reach the files
    del mapped
    listing = path / _EMPTY_ENTRIES
    if listing.is_file():
        for entry in _empty_entries(listing):
            data.set(tuple(entry["key"]), torch.zeros(entry["shape"], dtype=entry["dtype"]))
    return data


def _check_memmap_files(folder: Path) -> None:
    """Each entry of ``folder/meta.json`` (tensordict's memmap metadata, nested folders included) has a file of
    exactly its dtype x shape bytes."""
    meta_path = folder / "meta.json"
    meta = read_json(meta_path)
    if not isinstance(meta, dict):
        raise DataFileError(meta_path, "not tensordict memmap metadata (expected a JSON object)")
    for key, entry in meta.items():
        if not isinstance(entry, dict):
            continue  # batch size, device, class: tensordict's own bookkeeping
        if "type" in entry:
            _check_memmap_files(folder / key)
            continue
        dtype, shape = _dtype(entry.get("dtype"), meta_path, key), entry.get("shape")
        if (
            entry.get("is_nested")
            or not isinstance(shape, list)
            or not all(isinstance(n, int) and n >= 0 for n in shape)
        ):
            raise DataFileError(meta_path, f"{key}: unsupported or malformed shape {shape!r}")
        expected = math.prod(shape) * dtype.itemsize
        file = folder / f"{key}.memmap"
        if expected == 0 and not file.exists():
            continue
        if not file.is_file():
            raise DataFileError(file, f"missing (listed in {meta_path})")
        size = file.stat().st_size
        if size != expected:
            raise DataFileError(
                file,
                f"holds {size} bytes, but {meta_path} records {str(dtype).removeprefix('torch.')} {shape} = "
                f"{expected} bytes: the file is truncated or from another save",
            )


def _dtype(name: Any, source: Path, key: str) -> torch.dtype:
    dtype = getattr(torch, name.removeprefix("torch."), None) if isinstance(name, str) else None
    if not isinstance(dtype, torch.dtype):
        raise DataFileError(source, f"{key}: unknown dtype {name!r}")
    return dtype


def _empty_entries(listing: Path) -> list[dict]:
    """The zero-size entries recorded by ``save_tensordict``, checked: key parts, shape with a 0, dtype."""
    entries = read_json(listing)
    checked = []
    for i, entry in enumerate(entries if isinstance(entries, list) else [None]):
        ok = isinstance(entry, dict) and isinstance(entry.get("key"), list) and isinstance(entry.get("shape"), list)
        if not ok or not all(isinstance(k, str) for k in entry["key"]) or 0 not in entry["shape"]:
            raise DataFileError(listing, f"entry {i}: expected {{key: [str], shape: [int, with a 0], dtype}}")
        checked.append({**entry, "dtype": _dtype(entry.get("dtype"), listing, f"entry {i}")})
    return checked


def check_layout(data: TensorDictBase, expected: dict[Any, tuple[tuple[int, ...], torch.dtype]], source: Path) -> None:
    """``data`` holds every key of ``expected`` (key -> (full shape, dtype)) with that shape and dtype."""
    for key, (shape, dtype) in expected.items():
        if key not in data.keys(include_nested=True):
            raise DataFileError(source, f"{key}: missing")
        value = data.get(key)
        if tuple(value.shape) != tuple(shape) or value.dtype != dtype:
            found = f"{str(value.dtype).removeprefix('torch.')} {list(value.shape)}"
            raise DataFileError(source, f"{key}: {found}, expected {str(dtype).removeprefix('torch.')} {list(shape)}")


def _key_parts(key: str | tuple[str, ...]) -> list[str]:
    return [key] if isinstance(key, str) else list(key)
