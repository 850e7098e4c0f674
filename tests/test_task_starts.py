"""Start distributions of task.yaml: seeded draws inside the box, one start per search tree (its root, its
progress, its demos; a resumed search draws them again: tests/planner/test_search.py), bad boxes refused with
the file and key, and a task without one unchanged."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import torch
import yaml

from jacta_warp.backends import make_sim
from jacta_warp.config import ConfigError
from jacta_warp.planner.config import load_planner_config
from jacta_warp.planner.demos import DemoTarget, extract_demos
from jacta_warp.planner.rewards import weighted_distance
from jacta_warp.planner.search import Search
from jacta_warp.simulator import start_state
from jacta_warp.state import normalize_quaternions
from jacta_warp.task import load_task
from tests.conftest import cached_task, edited_task_copy


def search(task_name: str = "box_push", **overrides) -> Search:
    config = {"device": "cpu", "n_trees": 3, "batch_per_tree": 2, "capacity": 64, "max_nodes": 64, **overrides}
    return Search(cached_task(task_name), load_planner_config(config))


def test_draws_lie_in_the_box_and_repeat_per_stream() -> None:
    task = cached_task("box_push")
    assert task.has_start_distribution
    assert task.start_lower.tolist() == [-0.5, 8.5] and task.start_upper.tolist() == [0.5, 9.5]
    qpos, qvel = task.sample_starts(256, task.start_generator(3))
    assert qpos.shape == (256, task.nq) and qvel.shape == (256, task.nv)
    assert ((qpos >= task.start_lower) & (qpos <= task.start_upper)).all()
    assert (qvel == task.start_qvel).all()
    again, _ = task.sample_starts(256, task.start_generator(3))
    other, _ = task.sample_starts(256, task.start_generator(4))
    assert torch.equal(qpos, again) and not torch.equal(qpos, other)
    spread = (qpos.amax(0) - qpos.amin(0)) / (task.start_upper - task.start_lower)
    assert (spread > 0.9).all(), "every coordinate spread over its range"


def test_starts_are_independent_of_the_goals_of_the_same_stream() -> None:
    task = cached_task("box_push")  # both distributions have seed 0: a shared seed would repeat the numbers
    starts, _ = task.sample_starts(64, task.start_generator(0))
    goals, _ = task.sample_goals(64, task.goal_generator(0))
    box = task.object_qpos[0]
    u_start = (starts[:, box] - task.start_lower[box]) / (task.start_upper[box] - task.start_lower[box])
    u_goal = (goals[:, box] - task.goal_lower[box]) / (task.goal_upper[box] - task.goal_lower[box])
    assert abs(float(torch.corrcoef(torch.stack((u_start, u_goal)))[0, 1])) < 0.3


def test_the_seed_of_the_distribution_changes_the_draws(tmp_path, monkeypatch) -> None:
    edited_task_copy("box_push", tmp_path, monkeypatch)(lambda s: s["start_distribution"].update(seed=7))
    task, base = load_task("copy"), cached_task("box_push")
    assert not torch.equal(
        task.sample_starts(8, task.start_generator(0))[0], base.sample_starts(8, base.start_generator(0))[0]
    )


def test_quaternions_are_drawn_in_the_box_then_normalised(tmp_path, monkeypatch) -> None:
    def edit(spec: dict) -> None:
        start = spec["start"]["qpos"]
        lower, upper = list(start), list(start)
        for i in range(10, 14):  # the box's free-joint quaternion (w, x, y, z)
            lower[i], upper[i] = start[i] - 0.2, start[i] + 0.2
        spec["start_distribution"] = {"qpos_lower": lower, "qpos_upper": upper}

    edited_task_copy("spot_box_grasp", tmp_path, monkeypatch)(edit)
    task = load_task("copy")
    qpos, _ = task.sample_starts(32, task.start_generator(0))
    torch.testing.assert_close(qpos[:, 10:14].norm(dim=-1), torch.ones(32))
    assert qpos[:, 10:14].unique(dim=0).shape[0] == 32
    assert torch.equal(qpos[:, :10], task.start_qpos[:10].expand(32, -1))


@pytest.mark.parametrize(
    "name", ["box_push_friction", "box_push_2d_friction", "planar_hand_flip", "floating_hand_quarter_turn"]
)
def test_a_task_without_a_distribution_gives_its_start_and_draws_nothing(name: str) -> None:
    task = cached_task(name)
    assert not task.has_start_distribution
    generator = task.start_generator(0)
    state = generator.get_state()
    qpos, qvel = task.sample_starts(5, generator)
    assert torch.equal(qpos, task.start_qpos.expand(5, -1)) and torch.equal(qvel, task.start_qvel.expand(5, -1))
    assert torch.equal(generator.get_state(), state)


def test_without_a_distribution_every_root_is_the_nominal_start_held_still() -> None:
    s = search("box_push_friction")
    task = s.task
    assert torch.equal(s.start_qpos, task.start_qpos.expand(3, -1))
    assert torch.equal(s.start_qvel, task.start_qvel.expand(3, -1))
    held = make_sim(task, 1, "cpu", s.config.backend, max_action_steps=1).rollout(
        start_state(task, 1), torch.zeros(1, task.nu), 1, k_max=1
    )
    roots = s.tree.data["qpos"][:, 0]
    torch.testing.assert_close(roots, held["qpos"].expand(3, -1), rtol=0, atol=1e-6)
    distance = weighted_distance(task, task.start_qpos, task.start_qvel, task.goal_qpos, task.goal_qvel)
    torch.testing.assert_close(s.start_distance, distance.expand(3))


def test_every_tree_gets_its_own_start_as_root_the_same_for_the_same_seed() -> None:
    s = search()
    task = s.task
    starts, velocities = task.sample_starts(3, task.start_generator(0))
    assert torch.equal(s.start_qpos, starts) and torch.equal(s.start_qvel, velocities)
    assert len(set(starts[:, 1].tolist())) == 3 and len(set(starts[:, 0].tolist())) == 3
    # box_push at rest: holding still for one action leaves pusher and box where they start
    torch.testing.assert_close(s.tree.data["qpos"][:, 0], starts, rtol=0, atol=1e-6)
    torch.testing.assert_close(s.tree.data["setpoint"][:, 0], starts[:, task.robot_qpos])
    expected = weighted_distance(task, starts, velocities, s.task_goal_qpos, s.task_goal_qvel)
    torch.testing.assert_close(s.start_distance, expected)
    torch.testing.assert_close(s.progress(), torch.zeros(3), rtol=0, atol=1e-5)
    assert torch.equal(search().start_qpos, starts)
    assert not torch.equal(search(seed=1).start_qpos, starts)


def test_demos_start_at_their_trees_root() -> None:
    s = search(seed=3)
    for _ in range(12):
        s.tick()
    last = (s.tree.count - 1).tolist()  # each tree's newest node: a path of at least one action
    targets = [DemoTarget(t, n, s.task_goal_qpos[t], s.task_goal_qvel[t]) for t, n in enumerate(last)]
    assert min(last) > 0
    demos, errors = extract_demos(s.task, s.tree, targets, s.task.spec.success_threshold, backend=s.config.backend)
    roots = torch.cat((s.tree.data["qpos"][:, 0], s.tree.data["qvel"][:, 0]), -1)
    assert torch.equal(demos["observation"][:, 0], roots)
    assert float(errors.max()) < 1e-5


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (
            lambda s: s["start_distribution"].update(qpos_lower=[0.6, 8.5]),
            r"copy/task\.yaml: start_distribution\.qpos_lower\[0\]: 0\.6 exceeds qpos_upper\[0\] = 0\.5",
        ),
        (
            lambda s: s["start_distribution"].update(qpos_upper=[0.5]),
            r"copy/task\.yaml: start_distribution\.qpos_upper: expected 2 values, got 1",
        ),
        (
            lambda s: s["start_distribution"].update(qpos_lower=[-0.5, float("nan")]),
            r"copy/task\.yaml: start_distribution\.qpos_lower\[1\]: expected a finite number",
        ),
        (
            lambda s: s["start_distribution"].update(seed=-1),
            r"copy/task\.yaml: start_distribution\.seed: must be in \[0, 9223372036854775808\), got -1",
        ),
        (
            lambda s: s["start_distribution"].update(qpos_upper=[0.5, 400.0]),
            r"copy/task\.yaml: start_distribution\.qpos_upper\[1\]: \|400\| exceeds sanity\.max_abs_qpos = 100",
        ),
        (
            lambda s: s["start"].update(qpos=[0.0, 9.7]),
            r"copy/task\.yaml: start\.qpos\[1\]: 9\.7 lies outside start_distribution \[8\.5, 9\.5\]",
        ),
        (
            lambda s: s["start_distribution"].update(qpos_lower=[-11.0, 8.5]),
            r"copy/task\.yaml: start_distribution\.qpos_lower \(robot joint\)\[0\]: -11 lies outside ctrlrange",
        ),
        (
            lambda s: s["start_distribution"].update(qpos_upper=[0.5, 10.6]),
            r"copy/task\.yaml: start_distribution: holds a start at distance 0 from goal_distribution",
        ),
        (
            lambda s: s["start_distribution"].update(bound_lower=[8.5, -0.5]),
            r"copy/task\.yaml: start_distribution\.bound_lower: unknown key",
        ),
        (  # 2**63 would repeat seed 0's draws (the generators' seeds are 63-bit)
            lambda s: s["start_distribution"].update(seed=2**63),
            r"copy/task\.yaml: start_distribution\.seed: must be in \[0, 9223372036854775808\), "
            r"got 9223372036854775808",
        ),
        (
            lambda s: s["start_distribution"].update(qpos_upper=[0.5, int("1" + "0" * 400)]),
            r"copy/task\.yaml: start_distribution\.qpos_upper\[1\]: expected a finite number, "
            r"got an integer of about 1e400",
        ),
    ],
)
def test_bad_distributions_name_file_and_key(tmp_path, monkeypatch, edit, match) -> None:
    edited_task_copy("box_push", tmp_path, monkeypatch)(edit)
    with pytest.raises(ConfigError, match=match) as error:
        load_task("copy")
    assert "\n" not in str(error.value)


def test_a_zero_width_box_is_a_fixed_start(tmp_path, monkeypatch) -> None:
    fixed = [0.25, 9.25]
    edited_task_copy("box_push", tmp_path, monkeypatch)(
        lambda s: (s["start"].update(qpos=fixed), s["start_distribution"].update(qpos_lower=fixed, qpos_upper=fixed))
    )
    task = load_task("copy")
    qpos, _ = task.sample_starts(16, task.start_generator(0))
    assert torch.equal(qpos, torch.tensor(fixed).expand(16, -1))


def test_a_quaternion_box_may_hold_the_zero_quaternion_whose_draw_is_the_identity(tmp_path, monkeypatch) -> None:
    def edit(spec: dict) -> None:  # w and z in [0, 1], as allegro_hand's state_bounds: a corner at (0, 0, 0, 0)
        start = spec["start"]["qpos"]
        spec["start_distribution"] = {"qpos_lower": [*start[:10], 0.0, 0.0, 0.0, 0.0], "qpos_upper": [*start[:13], 1.0]}

    edited_task_copy("spot_box_grasp", tmp_path, monkeypatch)(edit)
    task = load_task("copy")
    qpos, _ = task.sample_starts(64, task.start_generator(0))
    torch.testing.assert_close(qpos[:, 10:14].norm(dim=-1), torch.ones(64))
    corner = task.start_lower.expand(2, -1)  # the draw u = 0 (once in 2**48 draws here)
    identity = torch.tensor([1.0, 0.0, 0.0, 0.0])
    assert torch.equal(normalize_quaternions(task.layout, corner)[:, 10:14], identity.expand(2, -1))


def test_draws_and_generators_refuse_bad_counts_and_streams() -> None:
    task = cached_task("box_push")
    assert task.sample_starts(0, task.start_generator(0))[0].shape == (0, task.nq)
    with pytest.raises(ValueError, match=r"sample_starts: n must be an integer >= 0, got -1"):
        task.sample_starts(-1, task.start_generator(0))
    for stream in (-1, 2**63, 1.5):  # -1 used to draw stream 2**64 - 1's starts, 2**63 stream 0's goals
        with pytest.raises(ValueError, match=r"stream must be an integer in \[0, 2\*\*63\), got"):
            task.start_generator(stream)
        with pytest.raises(ValueError, match=r"stream must be an integer in \[0, 2\*\*63\), got"):
            task.goal_generator(stream)


BALL_SCENE = """<mujoco>
  <worldbody>
    <body name="pusher">
      <joint name="pusher_x" type="slide" axis="1 0 0" damping="1" range="-1 1"/>
      <geom type="sphere" size="0.05" mass="1"/>
      <site name="pusher_site"/>
    </body>
    <body name="lid" pos="0 0 1">
      <joint name="lid" type="ball" limited="true" range="0 30" damping="1"/>
      <geom type="box" size="0.1 0.1 0.02" mass="1"/>
      <site name="lid_site"/>
    </body>
  </worldbody>
  <actuator><position joint="pusher_x" kp="10" ctrllimited="true" ctrlrange="-1 1"/></actuator>
</mujoco>
"""
"""A pusher and a lid on a ball joint limited to 30 degrees (0.524 rad) of rotation."""


def ball_task(folder: Path, start_quat: list[float], box_quat: tuple[list[float], list[float]] | None) -> None:
    """Write the ball-joint task to ``folder`` (start rotation ``start_quat``, optional start box of the lid)."""
    half = math.radians(10) / 2
    goal = [0.0, math.cos(half), math.sin(half), 0.0, 0.0]  # the lid turned 10 degrees about x
    spec = {
        "robot_joints": ["pusher_x"],
        "object_joints": ["lid"],
        "start": {"qpos": [0.0, *start_quat], "qvel": [0.0] * 4},
        "goal": {"qpos": goal, "qvel": [0.0] * 4},
        "state_bounds": {"qpos_lower": goal, "qpos_upper": goal, "qvel_lower": [0.0] * 4, "qvel_upper": [0.0] * 4},
        "distance_weights": {
            "robot_position": [0.0],
            "robot_velocity": [0.0],
            "object_position": [1.0] * 3,
            "object_velocity": [0.1] * 3,
        },
        "proximity": {"sensors": [{"robot_site": "pusher_site", "object_site": "lid_site"}], "weight": 1.0},
        "reachability_weight": 1.0,
        "action": {"time_step": 0.4, "magnitude": [0.4]},
        "horizon": 10,
    }
    if box_quat is not None:
        spec["start_distribution"] = {"qpos_lower": [0.0, *box_quat[0]], "qpos_upper": [0.0, *box_quat[1]]}
    folder.mkdir()
    (folder / "scene.xml").write_text(BALL_SCENE)
    (folder / "task.yaml").write_text(yaml.safe_dump(spec))


@pytest.mark.parametrize(
    ("start_quat", "box_quat", "match"),
    [
        (  # the nominal start turned 40 degrees about z
            [math.cos(math.radians(20)), 0.0, 0.0, math.sin(math.radians(20))],
            None,
            r"ball/task\.yaml: start\.qpos\[1:5\]: joint 'lid' turns 0\.698 rad, beyond its range 0\.524 rad",
        ),
        (  # corners (1, 0.3, 0.3, 0): up to 2 atan(0.3 sqrt 2) = 0.80 rad
            [1.0, 0.0, 0.0, 0.0],
            ([1.0, -0.3, -0.3, 0.0], [1.0, 0.3, 0.3, 0.0]),
            r"ball/task\.yaml: start_distribution\.qpos_lower/qpos_upper\[1:5\]: joint 'lid' turns up to 0\.802 rad, "
            r"beyond its range 0\.524 rad",
        ),
    ],
)
def test_a_start_beyond_a_ball_joints_range_is_refused(tmp_path, monkeypatch, start_quat, box_quat, match) -> None:
    ball_task(tmp_path / "ball", start_quat, box_quat)
    monkeypatch.setenv("JACTA_ENVS", str(tmp_path))
    with pytest.raises(ConfigError, match=match):
        load_task("ball")


def test_a_start_box_inside_a_ball_joints_range_loads_and_draws_unit_quaternions_within_it(
    tmp_path, monkeypatch
) -> None:
    ball_task(tmp_path / "ball", [1.0, 0.0, 0.0, 0.0], ([1.0, -0.1, -0.1, -0.1], [1.0, 0.1, 0.1, 0.1]))
    monkeypatch.setenv("JACTA_ENVS", str(tmp_path))
    task = load_task("ball")
    quat = task.sample_starts(256, task.start_generator(0))[0][:, 1:5]
    torch.testing.assert_close(quat.norm(dim=-1), torch.ones(256))
    angle = 2 * torch.atan2(quat[:, 1:].norm(dim=-1), quat[:, 0].abs())
    assert float(angle.max()) <= math.radians(30)


def test_a_start_box_beyond_a_joint_range_is_refused(tmp_path, monkeypatch) -> None:
    def edit(spec: dict) -> None:
        start = spec["start"]["qpos"]
        spec["start_distribution"] = {"qpos_lower": list(start), "qpos_upper": [*start[:6], 3.0]}

    edited_task_copy("planar_hand", tmp_path, monkeypatch)(edit)
    with pytest.raises(ConfigError, match=r"start_distribution\.qpos_upper\[6\]: 3 lies outside the range \[0, 2\.4\]"):
        load_task("copy")
