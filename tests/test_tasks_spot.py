"""Spot tasks: paper dimensions, bosdyn joint names, scenes in sync with their generator, valid random rollouts."""

from __future__ import annotations

import runpy
from pathlib import Path

import pytest
import torch
from conftest import cached_sim, cached_task

LEGS = ["fl.hx", "fl.hy", "fl.kn", "fr.hx", "fr.hy", "fr.kn", "hl.hx", "hl.hy", "hl.kn", "hr.hx", "hr.hy", "hr.kn"]
ARM = ["arm0.sh0", "arm0.sh1", "arm0.el0", "arm0.el1", "arm0.wr0", "arm0.wr1", "arm0.f1x"]
"""bosdyn-client joint names (Spot SDK, python/examples/joint_control/constants.py)."""

SPOT_TASKS = {
    # name: (state dim, action dim, robot joints in action order)
    "spot_box_grasp": (27, 7, ARM),  # Table tab:timings: observation 54, action 7
    "spot_ball_turn": (37, 12, LEGS),  # observation 74, action 12
    # The table lists observation 84; 14 hinges and a free-jointed stool give state 41 (observation 82),
    # as in the Jacta reference model of this task (see envs/spot_stool_lift/scene.xml).
    "spot_stool_lift": (41, 14, [f"spot1/{j}" for j in ARM] + [f"spot2/{j}" for j in ARM]),
}


@pytest.mark.parametrize("name", sorted(SPOT_TASKS))
def test_spot_task_dimensions_and_joint_names(name: str) -> None:
    task = cached_task(name)
    state_dim, action_dim, joints = SPOT_TASKS[name]
    m = task.mj_model
    assert task.nq + task.nv == state_dim
    assert task.nu == action_dim
    assert task.spec.robot_joints == joints
    assert [m.joint(int(m.actuator_trnid[a, 0])).name for a in task.actuators] == joints
    assert [m.actuator(int(a)).name for a in task.actuators] == joints, "actuators are named like their joints"
    assert task.spec.object_joints and all(int(m.jnt_type[m.joint(j).id]) == 0 for j in task.spec.object_joints)
    assert task.physics_steps_per_action * task.timestep == pytest.approx(0.4)
    assert (task.distance_weights[task.robot_dofs] == 0).all()
    assert torch.allclose(task.distance_weights[task.nv + task.object_dofs], torch.tensor(0.1))
    assert task.spec.capacity is not None
    assert all(m.geom(g).type != 7 for g in range(m.ngeom)), "primitives only, no meshes"
    # every robot joint is position controlled with gains and a command range inside its joint range
    assert (m.actuator_gainprm[task.actuators, 0] > 0).all() and (m.actuator_biasprm[task.actuators, 2] < 0).all()
    jnt = m.actuator_trnid[task.actuators, 0]
    assert (m.dof_damping[m.jnt_dofadr[jnt]] > 0).all()
    assert (task.ctrl_lower.numpy() >= m.jnt_range[jnt, 0] - 1e-6).all()
    assert (task.ctrl_upper.numpy() <= m.jnt_range[jnt, 1] + 1e-6).all()
    start = task.start_qpos[task.robot_qpos]
    assert ((start >= task.ctrl_lower) & (start <= task.ctrl_upper)).all(), "start pose inside the command range"


def test_spot_scenes_match_their_generator() -> None:
    path = Path(__file__).resolve().parent.parent / "tools" / "make_spot_scenes.py"
    scenes = runpy.run_path(str(path), run_name="make_spot_scenes")["SCENES"]
    for name, build in scenes.items():
        assert (cached_task(name).folder / "scene.xml").read_text() == build(), f"rerun {path.name} for {name}"


@pytest.mark.parametrize("name", sorted(SPOT_TASKS))
def test_spot_random_rollout_stays_valid(name: str) -> None:
    """Random relative commands (uniform in ±magnitude) for 2 x 0.8 s: no invalid world, no overflow."""
    sim = cached_sim(name, 8)
    task = sim.task
    state = sim.default_state()
    for _ in range(2):
        action = (torch.rand(sim.nworld, task.nu) * 2 - 1) * task.action_magnitude
        out = sim.rollout(state, action, 2)
        assert out["valid"].all()
        assert torch.isfinite(out["qpos"]).all() and torch.isfinite(out["sensor"]).all()
        state = out
    # the object stays in the scene and the robot tracks its commands to within a few degrees
    assert (out["qpos"][:, task.object_qpos[2]] > 0).all()
    err = (out["qpos"][:, task.robot_qpos] - out["setpoint"]).abs()
    assert err.median() < 0.1
