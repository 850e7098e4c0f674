"""Goal distributions of task.yaml: seeded draws inside the box, the same goals for the same stream, and bad
boxes refused with the file and key."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest
import torch

from jacta_warp.config import ConfigError
from jacta_warp.task import load_task
from tests.conftest import cached_task, edited_task_copy


@pytest.fixture
def planar_hand(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Callable[[Callable[[dict], object]], None]:
    """Write planar_hand with ``edit(spec)`` applied as task ``copy``."""
    return edited_task_copy("planar_hand", tmp_path, monkeypatch)


@pytest.mark.parametrize("name", ["box_push", "box_push_2d", "planar_hand", "floating_hand"])
def test_draws_lie_in_the_box_and_repeat_per_stream(name: str) -> None:
    task = cached_task(name)
    qpos, qvel = task.sample_goals(256, task.goal_generator(3))
    assert qpos.shape == (256, task.nq) and qvel.shape == (256, task.nv)
    assert ((qpos >= task.goal_lower) & (qpos <= task.goal_upper)).all()
    assert (qvel == task.goal_qvel).all()
    again, _ = task.sample_goals(256, task.goal_generator(3))
    other, _ = task.sample_goals(256, task.goal_generator(4))
    assert torch.equal(qpos, again) and not torch.equal(qpos, other)
    # every coordinate with a range is spread over it (a box, not one point)
    ranged = task.goal_upper > task.goal_lower
    assert ranged.any()
    spread = (qpos.amax(0) - qpos.amin(0))[ranged] / (task.goal_upper - task.goal_lower)[ranged]
    assert (spread > 0.9).all()


def test_the_seed_of_the_distribution_changes_the_draws(planar_hand) -> None:
    planar_hand(lambda s: s["goal_distribution"].update(seed=7))
    task, base = load_task("copy"), cached_task("planar_hand")
    assert not torch.equal(
        task.sample_goals(8, task.goal_generator(0))[0], base.sample_goals(8, base.goal_generator(0))[0]
    )


def test_a_task_without_a_distribution_gives_its_goal_and_draws_nothing() -> None:
    task = cached_task("box_push_friction")
    generator = task.goal_generator(0)
    state = generator.get_state()
    qpos, qvel = task.sample_goals(5, generator)
    assert torch.equal(qpos, task.goal_qpos.expand(5, -1)) and torch.equal(qvel, task.goal_qvel.expand(5, -1))
    assert torch.equal(generator.get_state(), state)


def test_search_trees_get_their_own_goals_the_same_for_the_same_seed() -> None:
    from jacta_warp.planner.config import load_planner_config
    from jacta_warp.planner.search import Search

    task = cached_task("box_push")

    def goals(seed: int) -> torch.Tensor:
        config = load_planner_config({"device": "cpu", "n_trees": 3, "batch_per_tree": 1, "max_nodes": 8, "seed": seed})
        return Search(task, config).task_goal_qpos

    first = goals(0)
    assert torch.equal(first, goals(0)) and not torch.equal(first, goals(1))
    assert len(set(first[:, 1].tolist())) == 3
    assert torch.equal(first, task.sample_goals(3, task.goal_generator(0))[0])


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (
            lambda s: s["goal_distribution"].update(qpos_lower=[0.2, 0.2, 3.14159265, 0, 0, 0, 0]),
            r"copy/task\.yaml: goal_distribution\.qpos_lower\[0\]: 0\.2 exceeds qpos_upper\[0\] = 0\.1",
        ),
        (
            lambda s: s["goal_distribution"].update(qpos_upper=[0.1, 0.4]),
            r"copy/task\.yaml: goal_distribution\.qpos_upper: expected 7 values, got 2",
        ),
        (
            lambda s: s["goal_distribution"].update(qpos_upper=[0.1, 0.4, 3.14159265, 0, 0, 0, 3.0]),
            r"goal_distribution\.qpos_upper\[6\]: 3 lies outside the range \[0, 2\.4\] of joint 'left_distal'",
        ),
        (
            lambda s: s["goal_distribution"].update(qpos_upper=[0.1, 400.0, 3.14159265, 0, 0, 0, 0]),
            r"goal_distribution\.qpos_upper\[1\]: \|400\| exceeds sanity\.max_abs_qpos = 100",
        ),
        (
            lambda s: s["goal_distribution"].update(qpos_lower=[-0.1, 0.2, float("nan"), 0, 0, 0, 0]),
            r"goal_distribution\.qpos_lower\[2\]: expected a finite number",
        ),
        (
            lambda s: s["goal_distribution"].update(seed=-1),
            r"goal_distribution\.seed: must be in \[0, 9223372036854775808\), got -1",
        ),
        (  # a seed of 2**63 drew seed 0's goals
            lambda s: s["goal_distribution"].update(seed=2**63),
            r"goal_distribution\.seed: must be in \[0, 9223372036854775808\), got 9223372036854775808",
        ),
        (
            lambda s: (
                s["state_bounds"].update(qpos_upper=[0.2, 0.4, 3.14159265, 0, 0, 0, 0]),
                s["goal"].update(qpos=[0.15, 0.3, 3.14159265, 0, 0, 0, 0]),
            ),
            r"goal\.qpos\[0\]: 0\.15 lies outside goal_distribution \[-0\.1, 0\.1\]",
        ),
        (
            lambda s: (
                s["goal_distribution"].update(qpos_lower=[-0.1, 0.2, 0.0, 0, 0, 0, 0]),
                s["state_bounds"].update(qpos_lower=[-0.1, 0.2, 0.0, 0, 0, 0, 0]),
            ),
            r"start_distribution: holds a start at distance 0 from goal_distribution under distance_weights",
        ),
    ],
)
def test_bad_distributions_name_file_and_key(planar_hand, edit, match) -> None:
    planar_hand(edit)
    with pytest.raises(ConfigError, match=match):
        load_task("copy")
