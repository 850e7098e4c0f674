"""Saved demonstrations name their task; demos of another task, non-finite or with padding past the mask are
refused when they are loaded, before any training."""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from pathlib import Path

import pytest
import torch
from conftest import cached_task
from tensordict import TensorDict

from jacta_rl.cli import main as train_main
from jacta_warp.files import DataFileError
from jacta_warp.planner.demos import load_demos, save_demos


def valid_demos(state: int = 4, nu: int = 1) -> TensorDict:
    """Two box_push-sized demos [2, 4]: 3 and 2 real steps, the first ends at its goal."""
    mask = torch.tensor([[True, True, True, False], [True, True, False, False]])
    last = torch.zeros(2, 4, 1, dtype=torch.bool)
    last[0, 2], last[1, 1] = True, True
    success = torch.zeros_like(last)
    success[0, 2] = True
    return TensorDict(
        {
            "observation": torch.randn(2, 4, state),
            "goal": torch.randn(2, 4, state),
            "action": torch.randn(2, 4, nu),
            "setpoint": torch.randn(2, 4, nu),
            "mask": mask,
            "next": {
                "observation": torch.randn(2, 4, state),
                "reward": torch.where(success, 0.0, -1.0),
                "success": success,
                "done": last.clone(),
                "terminated": torch.zeros_like(last),
                "truncated": last.clone(),
            },
        },
        batch_size=[2, 4],
    )


def saved(tmp_path: Path, change: Callable[[TensorDict], None] | None = None) -> Path:
    demos = valid_demos()
    if change is not None:
        change(demos)
    save_demos(demos, tmp_path / "demos", cached_task("box_push"))
    return tmp_path / "demos"


def test_demos_record_their_task_and_load_for_it(tmp_path: Path) -> None:
    path = saved(tmp_path)
    task = cached_task("box_push")
    assert json.loads((path / "task.json").read_text()) == {"task": "box_push", "task_digest": task.digest}
    assert torch.equal(load_demos(path, task)["mask"], valid_demos()["mask"])
    assert torch.equal(load_demos(path, "box_push")["mask"], valid_demos()["mask"])  # a name, as JactaEnv takes
    with pytest.raises(DataFileError, match=r"holds demonstrations of task 'box_push', not 'box_push_2d'"):
        load_demos(path, "box_push_2d")  # was an AttributeError: 'str' object has no attribute 'name'


def test_demos_of_another_task_or_other_task_files_are_refused(tmp_path: Path) -> None:
    path = saved(tmp_path)
    with pytest.raises(DataFileError, match=r"demos: holds demonstrations of task 'box_push', not 'box_push_2d'"):
        load_demos(path, cached_task("box_push_2d"))
    edited = dataclasses.replace(cached_task("box_push"), digest="0" * 64)
    with pytest.raises(DataFileError, match=r"demos: was planned with other task files than those of 'box_push'"):
        load_demos(path, edited)
    with pytest.raises(DataFileError, match=r"is a jacta-plan run folder: give its demonstrations, .*/demos"):
        load_demos(tmp_path, cached_task("box_push"))
    (path / "task.json").unlink()
    with pytest.raises(DataFileError, match=r"demos/task\.json: missing"):
        load_demos(path, cached_task("box_push"))


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (
            lambda d: d["observation"].__setitem__((1, 0, 2), float("nan")),
            r"observation: non-finite value at \[1, 0, 2\]",
        ),
        (lambda d: d["next", "observation"].__setitem__((0, 3, 0), float("inf")), r"next\.observation: non-finite"),
        (lambda d: d["mask"].__setitem__((0, 1), False), r"mask of demo 0 is not a run of real steps from step 0"),
        (lambda d: d["mask"].__setitem__(1, False), r"mask of demo 1 is not a run of real steps"),
        (lambda d: d["next", "success"].__setitem__((1, 3), True), r"next\.success is set at step 3 of demo 1, past"),
        (lambda d: d["next", "done"].__setitem__((0, 3), True), r"next\.done is set at step 3 of demo 0, past"),
        (lambda d: d["next", "reward"].__setitem__((1, 0), 0.5), r"next\.reward at step 0 of demo 1 is not Eq\. 1"),
    ],
)
def test_non_finite_values_and_padding_past_the_mask_are_refused(tmp_path: Path, change, match: str) -> None:
    with pytest.raises(DataFileError, match=match):
        load_demos(saved(tmp_path, change), cached_task("box_push"))


def test_demos_of_other_sizes_are_refused(tmp_path: Path) -> None:
    save_demos(valid_demos(state=8, nu=2), tmp_path / "demos", cached_task("box_push"))
    with pytest.raises(DataFileError, match=r"observation: torch.float32 \[2, 4, 8\], expected float"):
        load_demos(tmp_path / "demos", cached_task("box_push"))


def test_jacta_train_refuses_demos_of_another_task_before_training(tmp_path: Path, capsys) -> None:
    demos, out = saved(tmp_path), tmp_path / "run"
    args = ["epochs=1", "cycles=1", "updates=1", "batch_size=8", "eval_episodes=1", "device=cpu", "quiet=true"]
    assert train_main(["task=box_push_2d", *args, f"demos={demos}", f"out={out}"]) == 2
    assert "holds demonstrations of task 'box_push', not 'box_push_2d'" in capsys.readouterr().err
    assert not (out / "checkpoint.pt").exists() and not (out / "metrics.csv").exists()
