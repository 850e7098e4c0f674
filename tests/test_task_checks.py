"""load_task refuses task files that used to load and give silent wrong results, naming file and key;
every shipped task still loads."""

from __future__ import annotations

import re
import shutil
from collections.abc import Callable
from contextlib import AbstractContextManager
from pathlib import Path

import pytest
import torch
import yaml

from jacta_warp.config import ConfigError
from jacta_warp.task import available_tasks, envs_dir, load_task

NAN, INF = float("nan"), float("inf")


@pytest.fixture
def box_push(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Callable[..., None]:
    """Write an edited copy of box_push_friction (its edits name its joints, ranges and values) as task ``copy``:
    ``edit(spec: dict)`` and/or ``scene(xml: str) -> str``."""
    folder = tmp_path / "copy"
    shutil.copytree(envs_dir() / "box_push_friction", folder)
    monkeypatch.setenv("JACTA_ENVS", str(tmp_path))

    def write(edit: Callable[[dict], object] | None = None, scene: Callable[[str], str] | None = None) -> None:
        spec = yaml.safe_load((folder / "task.yaml").read_text())
        if edit is not None:
            edit(spec)
        (folder / "task.yaml").write_text(yaml.safe_dump(spec))
        if scene is not None:
            (folder / "scene.xml").write_text(scene((folder / "scene.xml").read_text()))

    return write


def refused(match: str) -> AbstractContextManager:
    return pytest.raises(ConfigError, match=match)


@pytest.mark.parametrize("name", available_tasks())
def test_every_shipped_task_loads(name: str) -> None:
    assert len(load_task(name).digest) == 64


@pytest.mark.parametrize(
    ("key", "value", "match"),
    [
        (("distance_weights", "object_position"), [NAN], r"distance_weights\.object_position\[0\]: expected a finite"),
        (("proximity", "weight"), -1.0, r"proximity\.weight: must be >= 0, got -1"),
        (("reachability_weight",), INF, r"reachability_weight: expected a finite number, got inf"),
        (("success_threshold",), -0.1, r"success_threshold: must be in \(0, 1\)"),
        (("success_threshold",), 1.5, r"success_threshold: must be in \(0, 1\)"),
        (("success_threshold",), NAN, r"success_threshold: expected a finite number"),
        (("sanity", "max_abs_qpos"), 0.0, r"sanity\.max_abs_qpos: must be > 0"),
        (("sanity", "max_abs_qvel"), -1.0, r"sanity\.max_abs_qvel: must be > 0"),
        (("capacity",), {"nconmax": 0, "njmax": 8}, r"capacity\.nconmax: must be >= 1, got 0"),
        (
            ("planner", "action_distribution"),
            [NAN, 1.0, 1.0, 1.0],
            r"planner\.action_distribution\[0\]: expected a finite",
        ),
        (("learning", "epochs"), 0, r"learning\.epochs: must be >= 1, got 0"),
        (("action", "time_step"), INF, r"action\.time_step: expected a finite number"),
        (("action", "magnitude"), [0.0], r"action\.magnitude\[0\]: must be > 0"),
    ],
)
def test_non_finite_negative_and_out_of_range_numbers_name_file_and_key(box_push, key, value, match) -> None:
    def edit(spec: dict) -> None:
        *path, last = key
        for part in path:
            spec = spec[part]
        spec[last] = value

    box_push(edit)
    with refused(r"copy/task\.yaml: " + match):
        load_task("copy")


@pytest.mark.parametrize(
    ("old", "new", "match"),
    [
        ('range="-0.5 2.5"', 'range="-0.5 nan"', r"joint 'pusher_x': jnt_range is not finite"),
        ('ctrlrange="-0.5 2.5"', 'ctrlrange="-inf 2.5"', r"actuator 'pusher_x': actuator_ctrlrange is not finite"),
        ('damping="1"', 'damping="nan"', r"joint 'pusher_x': dof_damping is not finite"),
    ],
)
def test_non_finite_numbers_in_the_mjcf_name_the_element(box_push, old, new, match, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its NaN warning to MUJOCO_LOG.TXT in the working folder
    box_push(scene=lambda xml: xml.replace(old, new, 1))
    with refused(r"copy/scene\.xml \(with its includes\): " + match):
        load_task("copy")


def test_all_zero_distance_weights_say_so(box_push) -> None:
    box_push(lambda s: s["distance_weights"].update(object_position=[0.0], object_velocity=[0.0]))
    with refused(r"task\.yaml: distance_weights: all weights are zero"):
        load_task("copy")


def test_weights_whose_start_distance_overflows_float32_are_refused(box_push) -> None:
    box_push(lambda s: (s["distance_weights"].update(object_position=[3e38]), s["goal"].update(qpos=[0.0, 2.0])))
    with refused(r"task\.yaml: distance_weights: d\(start, goal\)\^2 overflows float32"):
        load_task("copy")


def test_start_equal_to_the_goal_under_the_weights_is_refused(box_push) -> None:
    box_push(lambda s: s["goal"].update(qpos=[1.0, 0.5]))  # only the pusher moves; its weight is 0
    with refused(r"task\.yaml: goal: the start already is the goal"):
        load_task("copy")


def test_start_and_goal_outside_joint_ranges_goal_box_and_sanity_bounds(box_push) -> None:
    box_push(lambda s: s["start"].update(qpos=[-3.0, 0.5]))
    with refused(r"start\.qpos\[0\]: -3 lies outside the range \[-0.5, 2.5\] of joint 'pusher_x'"):
        load_task("copy")
    box_push(lambda s: (s["start"].update(qpos=[0.0, 0.5]), s["goal"].update(qpos=[2.8, 1.5])))
    with refused(r"goal\.qpos\[0\]: 2.8 lies outside"):  # state bounds [-0.5, 2.3] and the joint range
        load_task("copy")
    box_push(lambda s: s["goal"].update(qpos=[0.0, 3.0]))
    with refused(r"goal\.qpos\[1\]: 3 lies outside state_bounds\.qpos \[0\.5, 2\.5\]"):
        load_task("copy")
    box_push(lambda s: (s["goal"].update(qpos=[0.0, 1.5]), s["sanity"].update(max_abs_qpos=1.0)))
    with refused(r"goal\.qpos\[1\]: \|1\.5\| exceeds sanity\.max_abs_qpos = 1: every world would be invalid"):
        load_task("copy")


def test_a_start_quaternion_must_have_unit_norm(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    folder = tmp_path / "grasp"
    shutil.copytree(envs_dir() / "spot_box_grasp", folder)
    spec = yaml.safe_load((folder / "task.yaml").read_text())
    spec["start"]["qpos"][10:14] = [0.0, 0.0, 0.0, 0.0]
    (folder / "task.yaml").write_text(yaml.safe_dump(spec))
    monkeypatch.setenv("JACTA_ENVS", str(tmp_path))
    with refused(r"start\.qpos\[10:14\]: quaternion of joint 'box' has norm 0"):
        load_task("grasp")


def test_a_task_without_robot_or_object_joints_says_so(box_push) -> None:
    """A model with nu = 0 (no actuator, every joint an object joint) was numpy's "need at least one array to
    concatenate"; so was a task without object joints."""
    no_actuator = r"\s*<actuator>.*?</actuator>"

    def everything_an_object(spec: dict) -> None:
        spec["robot_joints"], spec["object_joints"] = [], ["pusher_x", "box_x"]
        spec["action"]["magnitude"] = []

    box_push(everything_an_object, scene=lambda xml: re.sub(no_actuator, "", xml, flags=re.S))
    with refused(r"copy/task\.yaml: robot_joints: is empty: a task needs at least one, an actuated robot joint"):
        load_task("copy")
    box_push(lambda s: s.update(robot_joints=["pusher_x", "box_x"], object_joints=[]))
    with refused(r"copy/task\.yaml: object_joints: is empty: a task needs at least one, an object joint"):
        load_task("copy")


@pytest.mark.parametrize("timestep", ["0", "-0.002"])
def test_a_physics_step_that_is_not_positive_is_refused(box_push, timestep: str) -> None:
    """MuJoCo compiles both; 0 was a ZeroDivisionError, -0.002 "not a whole multiple of timestep -0.002"."""
    box_push(scene=lambda xml: re.sub(r'timestep="[^"]*"', f'timestep="{timestep}"', xml, count=1))
    with refused(rf"copy/scene\.xml \(with its includes\): <option timestep>: must be > 0 s, got {timestep}"):
        load_task("copy")


_POSITION = '<position name="pusher_x" joint="pusher_x" kp="400" kv="40"'


@pytest.mark.parametrize(
    ("actuator", "match"),
    [
        ('<motor name="pusher_x" joint="pusher_x"', r"\(its bias is not -kp q \(biasprm 0 0 0\)\)"),
        ('<velocity name="pusher_x" joint="pusher_x" kv="40"', r"its bias is not -kp q \(biasprm 0 0 -40\)"),
        ('<position name="pusher_x" joint="pusher_x" kp="0"', r"its gain is not a fixed kp > 0 \(kp 0\)"),
        (_POSITION + ' gear="2"', r"its gear is 2, not 1"),
        (
            '<general name="pusher_x" joint="pusher_x" dyntype="integrator" gainprm="400" biastype="affine" '
            'biasprm="0 -400 -40"',
            r"its dynamics mjDYN_INTEGRATOR are not a filter",
        ),
    ],
)
def test_an_actuator_that_is_not_a_position_servo_is_refused(box_push, actuator: str, match: str) -> None:
    """The action is a position reference sent as the actuator's control: a motor took it for a torque, a velocity
    actuator for a speed, kp=0 ignored it, a gear of 2 tracked half of it; each loaded and planned silently."""
    box_push(scene=lambda xml: xml.replace(_POSITION, actuator, 1))
    with refused(r"copy/task\.yaml: robot_joints\[0\]: actuator 'pusher_x' is not a position servo .*" + match):
        load_task("copy")


def test_a_filtered_position_actuator_still_loads(box_push) -> None:
    box_push(scene=lambda xml: xml.replace(_POSITION, _POSITION + ' timeconst="0.01"', 1))
    assert load_task("copy").mj_model.na == 1


@pytest.mark.parametrize(
    ("sensor", "match"),
    [
        (["pusher_front", "pusher_front"], r"object_site: site 'pusher_front' moves with none of the object joints"),
        (["box_back", "box_back"], r"robot_site: site 'box_back' moves with none of the robot joints"),
        (["fixed", "box_back"], r"robot_site: site 'fixed' moves with none of the robot joints"),
    ],
)
def test_a_proximity_sensor_pairs_a_robot_site_with_an_object_site(box_push, sensor: list, match: str) -> None:
    """A pair of one site (distance 0 everywhere), reversed roles, or a site on the world loaded, and the proximity
    reward and actions silently measured something else than robot-to-object distance."""
    box_push(
        lambda s: s["proximity"].update(sensors=[{"robot_site": sensor[0], "object_site": sensor[1]}]),
        scene=lambda xml: xml.replace("<worldbody>", '<worldbody><site name="fixed"/>', 1),
    )
    with refused(r"copy/task\.yaml: proximity\.sensors\[0\]\." + match):
        load_task("copy")


def test_object_bounds_must_fit_the_object_and_hold_start_and_goal(box_push) -> None:
    """object_bounds spans the object's qpos (box_push_friction: the box's x), lower <= upper, and holds the start
    and goal objects: a start outside would be an invalid root, a goal outside one no valid node can reach."""
    box_push(lambda s: s.update(object_bounds={"qpos_lower": [0.0, 0.0], "qpos_upper": [3.0, 3.0]}))
    with refused(r"object_bounds\.qpos_lower: expected 1 values, got 2"):
        load_task("copy")
    box_push(lambda s: s.update(object_bounds={"qpos_lower": [2.0], "qpos_upper": [1.0]}))
    with refused(r"object_bounds\.qpos_lower\[0\]: 2 exceeds qpos_upper\[0\] = 1"):
        load_task("copy")
    box_push(lambda s: s.update(object_bounds={"qpos_lower": [0.0], "qpos_upper": [1.0]}))
    with refused(r"goal\.qpos \(object joint\)\[0\]: 1\.5 lies outside object_bounds \[0, 1\]"):
        load_task("copy")
    box_push(lambda s: s.update(object_bounds={"qpos_lower": [0.6], "qpos_upper": [2.0]}))
    with refused(r"start\.qpos \(object joint\)\[0\]: 0\.5 lies outside object_bounds"):
        load_task("copy")
    box_push(lambda s: s.update(object_bounds={"qpos_lower": [0.0], "qpos_upper": [2.0]}))
    task = load_task("copy")
    qpos = torch.tensor([[0.0, 0.5], [0.0, 2.5], [9.0, -0.1]])
    assert task.object_inside(qpos).tolist() == [True, False, False], "only the object's coordinates count"
