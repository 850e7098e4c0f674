"""Search.load and Tree.load check a saved search against its metadata, its config and its task."""

from __future__ import annotations

import dataclasses
import json
import shutil
from collections.abc import Callable
from pathlib import Path

import pytest
from conftest import cached_task
from tensordict import TensorDict

from jacta_warp.files import DataFileError, load_tensordict, save_tensordict
from jacta_warp.planner.config import load_planner_config
from jacta_warp.planner.search import Search

CONFIG = {"device": "cpu", "n_trees": 2, "batch_per_tree": 4, "capacity": 60, "max_nodes": 60}


@pytest.fixture(scope="module")
def saved(tmp_path_factory: pytest.TempPathFactory) -> Path:
    search = Search(cached_task("box_push"), load_planner_config(CONFIG))
    for _ in range(4):
        search.tick()
    path = tmp_path_factory.mktemp("saved") / "search"
    search.save(path)
    return path


@pytest.fixture
def copy(saved: Path, tmp_path: Path) -> Path:
    shutil.copytree(saved, tmp_path / "search")
    return tmp_path / "search"


def edit_part(folder: Path, change: Callable[[TensorDict], None]) -> None:
    data = load_tensordict(folder)
    change(data)
    save_tensordict(data, folder)


def load(path: Path, task=None) -> Search:
    return Search.load(path, task or cached_task("box_push"), load_planner_config(CONFIG))


def test_an_intact_search_loads(copy: Path) -> None:
    assert load(copy).tree.count.min() > 1


def test_a_node_count_beyond_the_capacity_is_refused(copy: Path) -> None:
    edit_part(copy / "tree", lambda d: d["count"].__setitem__(0, 10**9))
    with pytest.raises(DataFileError, match=r"search/tree: tree 0 claims 1000000000 nodes, its capacity is 60"):
        load(copy)


def test_a_parent_that_is_not_an_earlier_node_is_refused(copy: Path) -> None:
    edit_part(copy / "tree", lambda d: d["nodes", "parent"].__setitem__((1, 3), 999))
    with pytest.raises(DataFileError, match=r"search/tree: tree 1 node 3: parent 999 is not an earlier node"):
        load(copy)


def test_state_of_another_layout_and_stale_node_indices_are_refused(copy: Path, saved: Path) -> None:
    edit_part(copy / "state", lambda d: d.set("beta", d["beta"][:1].clone()))
    with pytest.raises(DataFileError, match=r"search/state: beta: float32 \[1\], expected float32 \[2\]"):
        load(copy)
    shutil.rmtree(copy / "state")
    shutil.copytree(saved / "state", copy / "state")
    edit_part(copy / "state", lambda d: d["best_task_node"].__setitem__(0, 59))
    with pytest.raises(DataFileError, match=r"search/state: best_task_node: tree 0 points at node 59"):
        load(copy)


NAN = float("nan")


@pytest.mark.parametrize(
    ("part", "key", "index", "value", "match"),
    [
        ("state", "beta", 0, NAN, r"search/state: beta: not finite \(\[nan, "),  # was an IndexError in select_nodes
        ("state", "beta", 1, 0.0, r"search/state: beta: not > 0"),
        ("state", "n_e", 1, float("inf"), r"search/state: n_e: not finite"),
        ("state", "slot_k", (0, 2), 9, r"search/state: slot_k: outside \[1, 3\]"),
        ("state", "best_reward", 0, NAN, r"search/state: best_reward: NaN"),
        ("tree", ("nodes", "qpos"), (0, 1, 0), NAN, r"search/tree: tree 0 node 1: qpos is not finite"),
        ("tree", ("nodes", "reward"), (1, 2), NAN, r"search/tree: tree 1 node 2: reward is NaN"),
        ("tree", ("nodes", "action_type"), (0, 1), 7, r"search/tree: tree 0 node 1: action_type 7 is none of the four"),
        ("sim", "control_total", 0, -5, r"search/sim: snapshot world 0: action_steps \d, control_total -5"),
        ("sim", "action_steps", 3, 99, r"search/sim: snapshot world 3: action_steps 99"),
    ],
)
def test_numbers_no_search_reaches_are_refused(copy: Path, part: str, key, index, value, match: str) -> None:
    """A NaN beta was an IndexError deep in node selection; the others resumed silently (a NaN reward sorted first
    and was selected as the best node, a control_total of -5 or k of 99 left worlds that never finish)."""
    edit_part(copy / part, lambda d: d[key].__setitem__(index, value))
    with pytest.raises(DataFileError, match=match):
        load(copy)


def test_corrupt_or_incomplete_metadata_names_the_file(copy: Path) -> None:
    meta = json.loads((copy / "search.json").read_text())
    (copy / "search.json").write_text(json.dumps({k: v for k, v in meta.items() if k != "ticks"}))
    with pytest.raises(DataFileError, match=r"search\.json: missing ticks"):
        load(copy)
    (copy / "search.json").write_text(json.dumps({**meta, "goal_log": [{"tree": 0, "node": 10**6}]}))
    with pytest.raises(DataFileError, match=r"search\.json: goal_log entry"):
        load(copy)
    (copy / "search.json").write_bytes(b"\xff{")
    with pytest.raises(DataFileError, match=r"search\.json: corrupt JSON"):
        load(copy)


def test_a_search_made_with_other_task_files_is_refused(copy: Path) -> None:
    edited = dataclasses.replace(cached_task("box_push"), digest="0" * 64)  # same name, other task.yaml or scene
    with pytest.raises(DataFileError, match=r"search\.json: was made with other task files than those of 'box_push'"):
        load(copy, edited)
