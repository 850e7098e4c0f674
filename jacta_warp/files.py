"""Write-then-rename helpers, so an interrupted run never leaves a half-written file behind."""

from __future__ import annotations

import contextlib
import json
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import torch
from tensordict import TensorDict, TensorDictBase


def write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    tmp.replace(path)


def write_json(path: Path, data: Any) -> None:
    write_text(path, json.dumps(data, indent=1))


def save_figure(fig, path: Path, dpi: int = 120) -> None:
    """Save a matplotlib figure through a temporary file and close it."""
    import matplotlib.pyplot as plt

    path = Path(path)
    tmp = path.with_name(path.stem + ".tmp" + path.suffix)
    fig.savefig(tmp, dpi=dpi)
    plt.close(fig)
    tmp.replace(path)


@contextlib.contextmanager
def replace_folder(path: Path) -> Iterator[Path]:
    """Yield the (absent) temporary folder ``<path>.tmp`` to fill; afterwards it replaces ``path``. If the
    body raises, the temporary folder is removed and ``path`` is left as it was."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    shutil.rmtree(path, ignore_errors=True)
    tmp.rename(path)


_EMPTY_ENTRIES = "empty_entries.json"


def save_tensordict(data: TensorDictBase, path: Path) -> None:
    """Memory-map ``data`` under ``path`` (temporary folder, then rename).

    Zero-size entries (``act`` [N, 0] of a model without actuator state) are listed in a small JSON
    file instead: tensordict 0.13 silently drops them from a memmap, 0.15 keeps them.
    """
    empty = {key: value for key, value in data.items(include_nested=True, leaves_only=True) if value.numel() == 0}
    listed = [{"key": _key_parts(k), "shape": list(v.shape), "dtype": str(v.dtype)} for k, v in empty.items()]
    with replace_folder(path) as tmp:
        data.exclude(*empty).memmap(tmp)
        write_json(tmp / _EMPTY_ENTRIES, listed)


def load_tensordict(path: Path) -> TensorDict:
    """Read a folder written by ``save_tensordict``, zero-size entries included."""
    path = Path(path)
    data = TensorDict.load_memmap(path)
    listing = path / _EMPTY_ENTRIES
    if listing.is_file():
        for entry in json.loads(listing.read_text()):
            dtype = getattr(torch, entry["dtype"].removeprefix("torch."))
            data.set(tuple(entry["key"]), torch.zeros(entry["shape"], dtype=dtype))
    return data


def _key_parts(key: str | tuple[str, ...]) -> list[str]:
    return [key] if isinstance(key, str) else list(key)
