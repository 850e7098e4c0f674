"""A content digest of a task: its ``task.yaml`` and every file its MJCF model is built from.

Searches, demonstrations and checkpoints record it, so a resume or a training run can tell that the
task it is given is the one the data was made with (same name is not enough: an edited weight or scene
changes every reward). The YAML enters as its parsed mapping (comments and layout do not count); the
MJCF files (``<include>``s followed recursively, resolved as MuJoCo does: the main model's folder
first, then the including file's) and the asset files they name (meshes, textures, height fields,
skins) enter byte for byte.
"""

from __future__ import annotations

import hashlib
import json
import os
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

_ASSET_TAGS = ("mesh", "skin", "hfield", "texture")
_DIR_ATTRIBUTES = ("meshdir", "texturedir", "assetdir")


def task_digest(task_mapping: dict[str, Any], model_path: Path) -> str:
    """SHA-256 (hex) of the parsed ``task.yaml`` mapping and the model's files (see the module docstring)."""
    digest = hashlib.sha256()
    digest.update(json.dumps(task_mapping, sort_keys=True, default=str).encode())
    root = model_path.resolve().parent
    for path in model_files(model_path):
        digest.update(b"\0" + os.path.relpath(path, root).encode() + b"\0")  # a copied task folder keeps it
        digest.update(path.read_bytes())
    return digest.hexdigest()


def model_files(model_path: Path) -> list[Path]:
    """``model_path``, the MJCF files it includes (recursively) and the asset files they name, each once."""
    root = model_path.resolve().parent
    mjcf, assets, pending = [], [], [model_path.resolve()]
    directories = [root]
    while pending:
        path = pending.pop(0)
        if path in mjcf:
            continue
        mjcf.append(path)
        try:
            tree = ET.parse(path)
        except (ET.ParseError, OSError):
            continue  # MuJoCo compiled the model, so this is not a file it read: hash its bytes only
        for compiler in tree.iter("compiler"):
            directories += [root / compiler.get(a) for a in _DIR_ATTRIBUTES if compiler.get(a)]
        for include in tree.iter("include"):
            found = _resolve(include.get("file", ""), [root, path.parent])
            if found is not None:
                pending.append(found)
        for tag in _ASSET_TAGS:
            for element in tree.iter(tag):
                found = _resolve(element.get("file", ""), directories)
                if found is not None and found not in assets:
                    assets.append(found)
    return mjcf + assets


def _resolve(name: str, folders: list[Path]) -> Path | None:
    if not name:
        return None
    for folder in folders:
        candidate = (folder / name).resolve()
        if candidate.is_file():
            return candidate
    return None
