"""Task loading: the four planar tasks load with the paper's dimensions; bad files give clear errors."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
import torch
import yaml

from jacta_warp.config import ConfigError
from jacta_warp.task import load_task

# (state dim, action dim) from the paper's Table 6: observation = 2 x state.
DIMENSIONS = {"box_push": (4, 1), "box_push_2d": (8, 2), "planar_hand": (14, 4), "floating_hand": (18, 6)}


@pytest.mark.parametrize("name", sorted(DIMENSIONS))
def test_planar_tasks_have_paper_dimensions(name: str) -> None:
    task = load_task(name)
    state_dim, action_dim = DIMENSIONS[name]
    assert task.nq + task.nv == state_dim
    assert task.nu == action_dim
    assert task.physics_steps_per_action * task.timestep == pytest.approx(0.4)
    assert task.distance_weights.shape == (2 * task.nv,)
    assert (task.distance_weights[task.robot_dofs] == 0).all(), "robot state weight is zero (Appendix C)"
    assert torch.allclose(task.distance_weights[task.nv + task.object_dofs], torch.tensor(0.1))
    assert task.n_sensors >= 1


def test_unknown_task_lists_the_known_ones() -> None:
    with pytest.raises(ValueError, match=r"unknown task 'nope'.*box_push"):
        load_task("nope")


@pytest.fixture
def task_copy(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    """A writable copy of box_push under a temporary envs folder; returns (folder, spec dict, writer)."""
    folder = tmp_path / "copy"
    shutil.copytree(load_task("box_push").folder, folder)
    monkeypatch.setenv("JACTA_ENVS", str(tmp_path))
    spec = yaml.safe_load((folder / "task.yaml").read_text())

    def write(data: dict) -> None:
        (folder / "task.yaml").write_text(yaml.safe_dump(data))

    return folder, spec, write


def test_wrong_length_vector_names_file_and_key(task_copy) -> None:
    _, spec, write = task_copy
    spec["start"]["qpos"] = [0.0]
    write(spec)
    with pytest.raises(ConfigError, match=r"copy/task.yaml: start.qpos: expected 2 values, got 1"):
        load_task("copy")


def test_missing_site_names_the_key(task_copy) -> None:
    _, spec, write = task_copy
    spec["proximity"]["sensors"][0]["object_site"] = "no_such_site"
    write(spec)
    with pytest.raises(ConfigError, match=r"proximity.sensors\[0\].object_site: no site named 'no_such_site'"):
        load_task("copy")


def test_unknown_key_and_wrong_type(task_copy) -> None:
    _, spec, write = task_copy
    write({**spec, "horizn": 3})
    with pytest.raises(ConfigError, match="horizn: unknown key"):
        load_task("copy")
    write({**spec, "horizon": "long"})
    with pytest.raises(ConfigError, match="horizon: expected an integer"):
        load_task("copy")


def test_unknown_joint_and_unlisted_joint(task_copy) -> None:
    folder, spec, write = task_copy
    write({**spec, "robot_joints": ["elbow"]})
    with pytest.raises(ConfigError, match=r"robot_joints\[0\]: no joint named 'elbow'"):
        load_task("copy")
    write(spec)
    scene = (folder / "scene.xml").read_text()
    box = '<joint name="box_x" type="slide" axis="1 0 0" damping="1"/>'
    (folder / "scene.xml").write_text(scene.replace(box, box + '<joint name="box_z" type="slide" axis="0 0 1"/>'))
    with pytest.raises(ConfigError, match=r"joints \['box_z'\] are neither robot nor object joints"):
        load_task("copy")


def test_action_step_must_be_whole_physics_steps(task_copy) -> None:
    _, spec, write = task_copy
    spec["action"]["time_step"] = 0.405
    write(spec)
    with pytest.raises(ConfigError, match=r"action\.time_step"):
        load_task("copy")


def test_malformed_yaml_and_mjcf(task_copy) -> None:
    folder, spec, write = task_copy
    (folder / "task.yaml").write_text("robot_joints: [unclosed\n")
    with pytest.raises(ConfigError, match="malformed YAML"):
        load_task("copy")
    write(spec)
    (folder / "scene.xml").write_text("<mujoco><worldbody><body></mujoco>")
    with pytest.raises(ConfigError, match="malformed MJCF"):
        load_task("copy")


def test_a_directory_where_a_task_file_belongs_is_named_as_such(task_copy) -> None:
    """Both were reported as missing ("unknown task 'copy': no .../task.yaml", "MJCF file ... does not exist")."""
    folder, spec, write = task_copy
    write({**spec, "model": "."})
    with pytest.raises(ConfigError, match=r"copy/task\.yaml: model: MJCF file .*copy is not a file \(a directory\?\)"):
        load_task("copy")
    (folder / "task.yaml").unlink()
    (folder / "task.yaml").mkdir()
    with pytest.raises(
        ConfigError, match=r"copy/task\.yaml: is a directory \(or other non-file\), not the task's YAML"
    ):
        load_task("copy")
