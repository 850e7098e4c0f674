"""The task content digest: included MJCF files count, YAML comments do not, a copied folder keeps it."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from jacta_warp.task import envs_dir, load_task
from jacta_warp.task_digest import model_files


def test_included_mjcf_files_are_part_of_the_model() -> None:
    files = model_files(envs_dir() / "planar_hand_flip" / "scene.xml")
    assert [p.name for p in files] == ["scene.xml", "upward_hand.xml"]


def test_digest_follows_content_not_comments_or_location(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    shipped = load_task("planar_hand_flip").digest
    shutil.copytree(envs_dir(), tmp_path / "envs")
    monkeypatch.setenv("JACTA_ENVS", str(tmp_path / "envs"))
    assert load_task("planar_hand_flip").digest == shipped, "a copy of the same files is the same task"
    yaml_path = tmp_path / "envs" / "planar_hand_flip" / "task.yaml"
    yaml_path.write_text("# a new comment\n" + yaml_path.read_text())
    assert load_task("planar_hand_flip").digest == shipped, "comments do not change the task"
    shared = tmp_path / "envs" / "shared" / "upward_hand.xml"
    shared.write_text(shared.read_text().replace('damping="', 'damping="0.0', 1))
    assert load_task("planar_hand_flip").digest != shipped, "an edited included file changes the task"
