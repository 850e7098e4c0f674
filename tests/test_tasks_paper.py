"""The paper's four planar tasks carry the parameters their headers state (Table 4 of the paper, the public
reference's models and task files): the compiled model, not the XML text, is checked."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
import torch

from jacta_warp.mujoco_sim import MujocoSim
from jacta_warp.simulator import start_state
from tests.conftest import cached_task

EULER = int(mujoco.mjtIntegrator.mjINT_EULER)


def _joint(m: mujoco.MjModel, name: str):
    return m.joint(name)


def _actuator(m: mujoco.MjModel, joint: str) -> int:
    jid = m.joint(joint).id
    (found,) = [a for a in range(m.nu) if m.actuator_trnid[a, 0] == jid]
    return found


def _check_servo(m: mujoco.MjModel, joint: str, kp: float, ctrl: tuple[float, float], force: float) -> None:
    """A position servo of gain kp without kv: force = kp (ctrl - q), clamped to +-force."""
    a = _actuator(m, joint)
    assert m.actuator_gainprm[a, 0] == pytest.approx(kp)
    assert m.actuator_biasprm[a, :3] == pytest.approx([0.0, -kp, 0.0])
    assert m.actuator_ctrllimited[a] and m.actuator_ctrlrange[a] == pytest.approx(ctrl)
    assert m.actuator_forcelimited[a] and m.actuator_forcerange[a] == pytest.approx([-force, force])


def _body_mass(m: mujoco.MjModel, body: str) -> float:
    return float(m.body_mass[m.body(body).id])


def _common(name: str, horizon: int, p_a: list[float], object_weights: list[float], q_p: float, q_m: float):
    task = cached_task(name)
    m = task.mj_model
    assert m.opt.timestep == pytest.approx(0.01)
    assert int(m.opt.integrator) == EULER
    assert task.horizon == horizon and task.action_time_step == pytest.approx(0.4)
    assert task.spec.planner.action_distribution == p_a
    assert task.spec.learning.epochs == 150
    w = task.distance_weights.numpy()
    nv = task.nv
    assert w[task.object_dofs.numpy()] == pytest.approx(object_weights)
    assert w[nv + task.object_dofs.numpy()] == pytest.approx([0.1] * len(object_weights))
    assert w[task.robot_dofs.numpy()] == pytest.approx(0.0) and w[nv + task.robot_dofs.numpy()] == pytest.approx(0.0)
    assert task.spec.proximity.weight == q_p and task.spec.reachability_weight == q_m
    assert task.has_goal_distribution and task.has_start_distribution
    assert task.spec.action.multi_step == "retarget"  # the reference's end mode RELATIVE_TO_CURRENT_STATE
    return task, m


def _start_box(task, lower: list[float], upper: list[float]) -> None:
    assert task.start_lower.tolist() == pytest.approx(lower) and task.start_upper.tolist() == pytest.approx(upper)


def test_box_push() -> None:
    task, m = _common("box_push", 75, [1.0, 1.0, 2.0, 2.0], [1.0], 1.0, 1.0)
    for body in ("pusher", "box"):
        assert _body_mass(m, body) == pytest.approx(1.0)
        assert m.geom_size[m.geom(f"{body}_geom").id] == pytest.approx([0.25, 0.1, 0.1])
    for joint in ("pusher_x", "box_x"):
        assert m.dof_damping[_joint(m, joint).dofadr[0]] == pytest.approx(1.0)
        assert not m.jnt_limited[_joint(m, joint).id]
    _check_servo(m, "pusher_x", 10.0, (-10.0, 10.0), 1000.0)
    assert task.action_magnitude.tolist() == pytest.approx([0.4])
    assert task.start_qpos.tolist() == pytest.approx([0.0, 9.0])
    assert task.goal_lower[task.object_qpos].tolist() == pytest.approx([10.5])
    assert task.goal_upper[task.object_qpos].tolist() == pytest.approx([11.5])
    _start_box(task, [-0.5, 8.5], [0.5, 9.5])
    # the floor never touches the boxes: nothing but the pusher acts on the box
    floor = m.geom("floor").id
    assert m.geom_contype[floor] == 0 and m.geom_conaffinity[floor] == 0


def test_box_push_2d() -> None:
    task, m = _common("box_push_2d", 100, [6.0, 2.0, 2.0, 1.0], [1.0, 1.0], 0.001, 0.001)
    for body in ("pusher", "box"):
        assert _body_mass(m, body) == pytest.approx(1.0)
        g = m.geom(f"{body}_geom").id
        assert m.geom_size[g] == pytest.approx([0.25, 0.25, 0.1]) and m.geom_condim[g] == 1  # frictionless
    for joint in ("pusher_x", "pusher_y", "box_x", "box_y"):
        assert m.dof_damping[_joint(m, joint).dofadr[0]] == pytest.approx(1.0)
    _check_servo(m, "pusher_x", 10.0, (-3.5, 3.5), 1000.0)
    _check_servo(m, "pusher_y", 10.0, (-1.5, 1.5), 1000.0)
    assert task.action_magnitude.tolist() == pytest.approx([0.8, 0.8])
    assert task.start_qpos.tolist() == pytest.approx([0.0, 0.0, 2.0, 0.0])
    assert task.goal_lower[task.object_qpos].tolist() == pytest.approx([-2.5, -0.5])
    assert task.goal_upper[task.object_qpos].tolist() == pytest.approx([-1.5, 0.5])
    _start_box(task, [-0.5, -0.5, 1.5, -0.5], [0.5, 0.5, 2.5, 0.5])


def _check_fingers(m: mujoco.MjModel, kp: float, distal_ctrl: float, signs: dict[str, int]) -> None:
    """Two two-link fingers: 0.5 kg capsules of radius 0.05 m and half-length 0.05 m (1 kg proximal bodies
    with their middle sphere), hinge damping 2, ranges 1.57 / 2.4 rad, servos of gain kp."""
    for side, sign in signs.items():
        assert _body_mass(m, f"{side}_proximal") == pytest.approx(1.0)
        assert _body_mass(m, f"{side}_distal") == pytest.approx(0.5)
        for part, limit, ctrl in (("proximal", 1.57, 1.57), ("distal", 2.4, distal_ctrl)):
            j = _joint(m, f"{side}_{part}")
            assert m.dof_damping[j.dofadr[0]] == pytest.approx(2.0)
            assert sorted(sign * m.jnt_range[j.id]) == pytest.approx([0.0, limit])
            _check_servo(m, f"{side}_{part}", kp, tuple(sorted((0.0, sign * ctrl))), 1000.0)
            assert m.geom_size[m.geom(f"{side}_{part}_geom").id][:2] == pytest.approx([0.05, 0.05])


def _check_box(m: mujoco.MjModel) -> None:
    assert _body_mass(m, "box") == pytest.approx(0.4)
    assert m.geom_size[m.geom("box_geom").id] == pytest.approx([0.10, 0.075, 0.15])
    for joint in ("box_x", "box_z", "box_theta"):
        assert m.dof_damping[_joint(m, joint).dofadr[0]] == 0.0
    assert not m.jnt_limited[_joint(m, "box_theta").id]


def test_planar_hand() -> None:
    task, m = _common("planar_hand", 80, [1.0, 1.0, 2.0, 2.0], [1.0, 1.0, math.pi / 2], 0.01, 0.01)
    assert m.opt.gravity == pytest.approx([0.0, 0.0, -9.81])
    _check_fingers(m, 25.0, 2.4, {"left": 1, "right": -1})
    _check_box(m)
    assert np.isclose(m.geom_size[[m.geom("left_knuckle").id, m.geom("right_knuckle").id], 0], 0.05).all()
    assert _body_mass(m, "base") == pytest.approx(2.0)
    assert task.action_magnitude.tolist() == pytest.approx([0.8, 1.6, 0.8, 1.6])
    assert task.start_qpos[task.object_qpos].tolist() == pytest.approx([0.0, 0.2, 0.0])
    assert task.goal_lower[task.object_qpos].tolist() == pytest.approx([-0.1, 0.2, math.pi])
    assert task.goal_upper[task.object_qpos].tolist() == pytest.approx([0.1, 0.4, math.pi])
    _start_box(task, [-0.1, 0.2, 0, 0, 0, 0, 0], [0.1, 0.2, 0, 0, 0, 0, 0])


def test_floating_hand() -> None:
    task, m = _common("floating_hand", 100, [1.0, 1.0, 1.0, 1.0], [1.0, 2.0, math.pi / 2], 0.01, 0.01)
    _check_fingers(m, 35.0, math.pi / 2, {"left": 1, "right": 1})
    _check_box(m)
    for joint in ("wrist_x", "wrist_z"):
        j = _joint(m, joint)
        assert m.dof_damping[j.dofadr[0]] == pytest.approx(50.0) and m.jnt_range[j.id] == pytest.approx([-2.0, 2.0])
    _check_servo(m, "wrist_x", 35.0, (-2.0, 2.0), 1000.0)
    _check_servo(m, "wrist_z", 35.0, (0.2, 2.0), 1000.0)
    assert _body_mass(m, "wrist") == pytest.approx(2.0)
    hand = [m.body(b).id for b in ("wrist", "left_proximal", "left_distal", "right_proximal", "right_distal")]
    assert m.body_gravcomp[hand] == pytest.approx(1.0)
    knuckle = m.geom("left_knuckle").id
    assert m.geom_priority[knuckle] == 4 and m.geom_friction[knuckle, 0] == pytest.approx(0.5)
    assert m.geom_solref[knuckle] == pytest.approx([0.01, 1.0])
    assert m.geom_solimp[knuckle] == pytest.approx([0.01, 0.95, 0.001, 0.5, 2.0])
    assert task.action_magnitude.tolist() == pytest.approx([0.8, 0.8, 0.8, 1.6, 0.8, 1.6])
    assert task.start_qpos.tolist() == pytest.approx([0.0, 0.5, 0, 0, 0, 0, 0.0, 0.15, 0.0])
    assert task.goal_lower[task.object_qpos].tolist() == pytest.approx([-0.5, 0.15, math.pi])
    assert task.goal_upper[task.object_qpos].tolist() == pytest.approx([0.5, 0.5, math.pi])
    _start_box(task, [-0.5, 0.5, 0, 0, 0, 0, -0.5, 0.15, 0], [0.5, 1.0, 0, 0, 0, 0, 0.5, 0.15, 0])


@pytest.mark.parametrize("name", ["box_push", "box_push_2d", "planar_hand", "floating_hand"])
def test_start_rests(name: str) -> None:
    """The start state is at rest: one second of holding the start pose moves the object by < 1 mm."""
    task = cached_task(name)
    m, d = task.mj_model, mujoco.MjData(task.mj_model)
    d.qpos[:] = task.start_qpos.double().numpy()
    d.ctrl[task.actuators.numpy()] = task.start_qpos[task.robot_qpos].double().numpy()
    start = d.qpos[task.object_qpos.numpy()].copy()
    for _ in range(100):
        mujoco.mj_step(m, d)
    assert np.abs(d.qpos[task.object_qpos.numpy()] - start).max() < 1e-3


def test_a_steady_push_leaves_the_box_near_11_1_m() -> None:
    """box_push's pusher setpoint is clamped at 10 m and, pushing at full magnitude every step, leads the
    pusher by at most alpha_max = 0.4 m: the box slides to rest near 11.1 m. Goals beyond about 11.2 m
    (tolerance 5 % of ~2 m) need a swing (back off, then strike: the servo is underdamped), which the
    searches find only sometimes, so box_push's solve rate depends on how many goals a draw puts there."""
    task = cached_task("box_push")
    sim = MujocoSim(task, 2, max_action_steps=3)
    state = start_state(task, 2)
    push = torch.tensor([[0.4], [-0.4]])  # world 0 pushes, world 1 backs off
    for step in range(60):
        out = sim.rollout(state, push if step < 40 else -push.abs(), torch.tensor([1, 3], dtype=torch.int32))
        state = out.select("qpos", "qvel", "act", "setpoint")
    box = state["qpos"][:, 1]
    assert 11.0 < float(box[0]) < 11.2 and abs(float(state["qvel"][0, 1])) < 1e-3
    assert float(box[1]) == pytest.approx(9.0)


@pytest.mark.parametrize("name", ["box_push", "box_push_2d", "planar_hand", "floating_hand"])
def test_starts_drawn_from_the_start_box_do_not_penetrate(name: str) -> None:
    """Start draws are not checked for contact at run time, so each paper task's start box must hold only
    poses whose deepest contact penetration stays below the goal sampler's default bound (1 mm)."""
    task = cached_task(name)
    qpos, _ = task.sample_starts(64, task.start_generator(0))
    depth = MujocoSim(task, 64).penetration(qpos)
    assert float(depth.max()) < 1e-3
