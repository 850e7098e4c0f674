"""The Allegro hand, planar_hand_flip and the planar-hand baseline variants: dimensions, stability, goals."""

from __future__ import annotations

import itertools
import math

import mujoco
import numpy as np
import pytest
import torch
from conftest import cached_sim, cached_task

from jacta_warp.planner.rewards import goal_distance_ratio
from jacta_warp.state import qpos_difference

VARIANTS = ["planar_hand_rotate_90", "planar_hand_rotate_180", "planar_hand_throw"]
HAND_TASKS = ["allegro_hand", "planar_hand_flip", *VARIANTS]
# (observation dim = 2 (nq + nv), action dim): Table tab:timings (the variants are planar hands too).
DIMENSIONS = {"allegro_hand": (98, 18), **dict.fromkeys(["planar_hand_flip", *VARIANTS], (28, 4))}


@pytest.mark.parametrize("name", HAND_TASKS)
def test_task_dimensions_and_actuation(name: str) -> None:
    task = cached_task(name)
    m = task.mj_model
    observation, action = DIMENSIONS[name]
    assert 2 * (task.nq + task.nv) == observation
    assert task.nu == action
    assert task.physics_steps_per_action * task.timestep == pytest.approx(0.4)
    assert m.nmesh == 0, "primitives only"
    assert (task.distance_weights[task.robot_dofs] == 0).all()
    assert (task.distance_weights[task.nv + task.robot_dofs] == 0).all()
    assert torch.allclose(task.distance_weights[task.nv + task.object_dofs], torch.tensor(0.1))
    assert task.spec.capacity is not None
    for a in task.actuators.tolist():
        kp, kv = m.actuator_gainprm[a, 0], -m.actuator_biasprm[a, 2]
        assert kp > 0 and kv > 0 and m.actuator_biasprm[a, 1] == -kp, "a <position> actuator with kp and kv"
        assert m.actuator_ctrllimited[a]
    assert (m.dof_damping[task.robot_dofs.numpy()] > 0).all()


def test_allegro_parameters_follow_the_paper() -> None:
    task = cached_task("allegro_hand")
    spec = task.spec
    assert (task.nq, task.nv) == (25, 24)
    weights = task.distance_weights[task.object_dofs]
    assert weights.tolist() == [100.0, 100.0, 100.0, 1.0, 1.0, 10.0]
    assert spec.horizon == 50 and spec.learning.epochs == 300
    assert spec.planner.action_distribution == [1.0, 3.0, 2.0, 2.0]
    assert spec.proximity.weight == spec.reachability_weight == 0.01
    # the paper gives no magnitudes: joint motions of the reference's size (envs/allegro_hand/task.yaml)
    assert task.action_magnitude.tolist() == pytest.approx([0.2, 0.2] + [1.0] * 16)
    assert [s.robot_site for s in spec.proximity.sensors] == ["index_tip", "middle_tip", "ring_tip", "thumb_tip"]
    assert {s.object_site for s in spec.proximity.sensors} == {"cube_center"}
    m = task.mj_model
    cube = m.geom("cube")
    assert cube.type[0] == mujoco.mjtGeom.mjGEOM_BOX and np.allclose(cube.size, 0.03), "a 6 cm cube"
    assert sum(int(m.jnt_type[j]) == mujoco.mjtJoint.mjJNT_HINGE for j in range(m.njnt)) == 18


def test_allegro_goal_turns_the_cube_by_pi_about_z() -> None:
    task = cached_task("allegro_hand")
    obj_q, obj_d = task.object_qpos, task.object_dofs
    assert torch.allclose(task.goal_qpos[obj_q[:3]], task.start_qpos[obj_q[:3]])
    diff = qpos_difference(task.layout, task.goal_qpos, task.start_qpos)
    assert torch.allclose(diff[obj_d[3:]].abs(), torch.tensor([0.0, 0.0, math.pi]), atol=1e-6)


def test_allegro_start_is_at_rest() -> None:
    """Holding the start pose for one action step leaves the cube where it is."""
    task, sim = cached_task("allegro_hand"), cached_sim("allegro_hand", 2)
    out = sim.rollout(sim.default_state(), torch.zeros(2, task.nu), 1)
    assert out["valid"].all()
    moved = qpos_difference(task.layout, out["qpos"], task.start_qpos.expand(2, -1))[:, task.object_dofs]
    assert moved[:, :3].abs().max() < 2e-3 and moved[:, 3:].abs().max() < 0.02


def _cube_rotations() -> list[np.ndarray]:
    """The 24 turns that map a cube onto itself, as unit quaternions (w, x, y, z)."""
    quats = []
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product((-1.0, 1.0), repeat=3):
            mat = np.zeros((3, 3))
            mat[range(3), perm] = signs
            if np.linalg.det(mat) > 0:
                quat = np.zeros(4)
                mujoco.mju_mat2Quat(quat, mat.flatten())
                quats.append(quat)
    return quats


def _allegro_data(cube_qpos: list[float]) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """The Allegro start pose, its servos holding it, with the cube placed at ``cube_qpos`` (x, y, z, quat)."""
    task = cached_task("allegro_hand")
    m = task.mj_model
    d = mujoco.MjData(m)
    d.qpos[:] = task.start_qpos.double().numpy()
    d.qpos[task.object_qpos.numpy()] = cube_qpos
    d.ctrl[task.actuators.numpy()] = d.qpos[task.robot_qpos.numpy()]
    return m, d


def test_allegro_dropped_cube_is_no_closer_to_the_goal() -> None:
    """A cube that leaves the palm and comes to rest below the hand is, face up in any of its 24 orientations and
    even right under its start (the most favourable spot), farther from the goal than the start under the task's
    weights (Eq. 1's ratio > 1).

    Falls before the floor went 2 m down: on a table 0.15 m below, the cube lying upside down (turned pi about a
    horizontal axis: weight 1 instead of 10) had ratio 0.36, and searches dropped the cube there and stopped at
    progress 0.619."""
    task = cached_task("allegro_hand")
    start = task.start_qpos.double().numpy()[task.object_qpos.numpy()]
    m, d = _allegro_data([start[0], start[1] + 0.3, start[2], 1.0, 0.0, 0.0, 0.0])  # beside the hand
    for _ in range(round(3.0 / m.opt.timestep)):
        mujoco.mj_step(m, d)
    rest_z = float(d.qpos[task.object_qpos.numpy()[2]])
    assert abs(float(d.qvel[task.object_dofs.numpy()[2]])) < 1e-3, "the dropped cube came to rest"
    ratios = []
    for quat in _cube_rotations():
        qpos = task.start_qpos.clone()
        qpos[task.object_qpos] = torch.tensor([start[0], start[1], rest_z, *quat], dtype=qpos.dtype)
        ratio = goal_distance_ratio(task, qpos, torch.zeros(task.nv), task.start_qpos, task.start_qvel)
        ratios.append(float(ratio))
    assert min(ratios) > 1.0, f"a dropped cube at z {rest_z:.3f} m is at ratio {min(ratios):.3f} of the start's"


def test_allegro_cube_off_the_hand_leaves_its_bounds() -> None:
    """The planner's object_bounds hold the cube on the palm and turned, and none of it falling past the palm's edge
    (where, turned over, it used to count as up to 0.62 of the way)."""
    task = cached_task("allegro_hand")
    start = task.start_qpos
    states = start.repeat(5, 1)
    cube = task.object_qpos
    states[1, cube[3:]] = task.goal_qpos[cube[3:]]  # turned by pi: the goal
    states[2, cube[2]] = 0.01  # sinking past the palm's edge
    states[3, cube[2]] = -0.12  # on the old table, upside down
    states[3, cube[3:]] = torch.tensor([0.0, 1.0, 0.0, 0.0])
    states[4, cube[0]] = 0.3  # beyond the fingertips
    assert task.object_inside(states).tolist() == [True, True, False, False, False]


def test_allegro_goal_is_a_resting_grasp() -> None:
    """The goal is reachable within the joint and control ranges: the cube turned by pi about z looks as the start
    cube does (a cube's symmetry), so the start hand pose holds it there, at rest within Eq. 1's threshold."""
    task = cached_task("allegro_hand")
    m, d = _allegro_data(task.goal_qpos.double().numpy()[task.object_qpos.numpy()].tolist())
    robot = task.robot_qpos.numpy()
    low, high = m.actuator_ctrlrange[task.actuators.numpy()].T
    ctrl = d.ctrl[task.actuators.numpy()]
    assert ((ctrl >= low) & (ctrl <= high)).all()
    for _ in range(round(2.0 / m.opt.timestep)):
        mujoco.mj_step(m, d)
    qpos, qvel = torch.tensor(d.qpos, dtype=torch.float32), torch.tensor(d.qvel, dtype=torch.float32)
    ratio = goal_distance_ratio(task, qpos, qvel, task.start_qpos, task.start_qvel)
    assert float(ratio) < task.spec.success_threshold, float(ratio)
    assert np.abs(d.qpos[robot] - task.start_qpos.numpy()[robot]).max() < 0.05, "the hand holds its start pose"


@pytest.mark.parametrize("name", HAND_TASKS)
def test_random_rollout_stays_valid(name: str) -> None:
    """2 s of random relative commands (k = 1..3 base steps) at the task's capacity: no invalid world."""
    task, sim = cached_task(name), cached_sim(name, 16)
    state = sim.default_state()
    for _ in range(3):
        action = (torch.rand(16, task.nu) * 2 - 1) * task.action_magnitude
        k = torch.randint(1, 4, (16,), dtype=torch.int32)
        out = sim.rollout(state, action, k)
        assert out["valid"].all(), f"{int((~out['valid']).sum())} worlds invalid (overflow or blow-up)"
        assert torch.isfinite(out["qpos"]).all() and torch.isfinite(out["qvel"]).all()
        state = out.select("qpos", "qvel", "act", "setpoint")


@pytest.mark.parametrize(
    ("name", "angle"), [("planar_hand_rotate_90", math.pi / 2), ("planar_hand_rotate_180", math.pi)]
)
def test_rotate_goal_is_the_box_turned_on_the_floor(name: str, angle: float) -> None:
    task = cached_task(name)
    half = float(task.mj_model.geom("box_geom").size[2])
    box_x, box_z, box_theta = task.goal_qpos[task.object_qpos].tolist()
    assert box_theta == pytest.approx(angle, abs=1e-4)
    assert (box_x, box_z) == pytest.approx((0.0, half))
    assert task.start_qpos.tolist() == pytest.approx([0.0] * 4 + [0.0, half, 0.0]), "box flat on the floor"


@pytest.mark.parametrize(
    ("name", "reference"),
    [("planar_hand_rotate_180", "planar_hand_rotate_90"), ("planar_hand_throw", "planar_hand_flip")],
)
def test_variants_share_one_hand(name: str, reference: str) -> None:
    """Hand and box (bodies, joints, geoms but the floor, actuators) compile exactly as in the reference task."""
    ref, m = cached_task(reference).mj_model, cached_task(name).mj_model
    assert (m.nbody, m.njnt, m.nu) == (ref.nbody, ref.njnt, ref.nu)
    assert m.opt.timestep == ref.opt.timestep
    for field in ("body_pos", "body_quat", "body_mass", "jnt_axis", "jnt_range", "dof_damping", "dof_armature"):
        assert np.array_equal(getattr(m, field), getattr(ref, field)), field
    for field in ("actuator_gainprm", "actuator_biasprm", "actuator_ctrlrange"):
        assert np.array_equal(getattr(m, field), getattr(ref, field)), field
    for g in range(ref.ngeom):
        if ref.geom(g).name == "floor":  # scene, not hand: the throw's floor lies deeper
            continue
        geom = m.geom(ref.geom(g).name)
        assert np.array_equal(geom.size, ref.geom_size[g]) and np.array_equal(geom.friction, ref.geom_friction[g])


def _shelf_and_box(m: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Shelf centre, shelf half sizes and box half sizes, m."""
    shelf = m.geom("shelf")
    return shelf.pos.copy(), shelf.size.copy(), m.geom("box_geom").size.copy()


def test_throw_goal_rests_on_the_shelf() -> None:
    """The goal box lies on its side wholly on the shelf and stays there; its angle is not weighted."""
    task = cached_task("planar_hand_throw")
    m = task.mj_model
    (sx, _, sz), (hx, _, hz), (bx, _, bz) = _shelf_and_box(m)
    box_x, box_z, box_theta = task.goal_qpos[task.object_qpos].tolist()
    assert box_theta == pytest.approx(math.pi / 2) and box_z == pytest.approx(sz + hz + bx), "lying on the shelf top"
    assert abs(box_x - sx) <= hx - bz, "wholly on the shelf"
    assert task.distance_weights[task.object_dofs].tolist() == [1.0, 1.0, 0.0], "a place, any landing angle"
    # one second from the goal state: the box stays put and nothing penetrates
    d = mujoco.MjData(m)
    d.qpos[:] = task.goal_qpos.double().numpy()
    d.ctrl[:] = d.qpos[task.robot_qpos.numpy()]
    mujoco.mj_forward(m, d)
    assert all(c.dist > -1e-3 for c in d.contact[: d.ncon])
    for _ in range(round(1.0 / m.opt.timestep)):
        mujoco.mj_step(m, d)
    assert np.abs(d.qpos[task.object_qpos.numpy()] - task.goal_qpos[task.object_qpos].numpy()).max() < 2e-3


@pytest.mark.parametrize(
    ("box", "on_shelf"),
    [
        ((1.0, 0.15, math.pi / 2), True),  # lying, left end on the shelf edge
        ((1.3, 0.15, -math.pi / 2), True),  # lying, right end on the far edge
        ((1.0, 0.2, 2 * math.pi), True),  # standing, turned over twice
        ((0.9, 0.15, math.pi / 2), False),  # lying, 5 cm over the gap
        ((0.56, 0.15, math.pi / 2), False),  # lying on the fingertips
        ((1.15, -0.9, math.pi / 2), False),  # dropped to the floor below the shelf
    ],
)
def test_throw_success_is_resting_on_the_shelf(box: tuple[float, float, float], on_shelf: bool) -> None:
    """Eq. 1 with the task's ε holds for a box at rest wholly on the shelf and for nothing short of it."""
    task = cached_task("planar_hand_throw")
    qpos = task.start_qpos.clone()
    qpos[task.object_qpos] = torch.tensor(box, dtype=qpos.dtype)
    ratio = goal_distance_ratio(task, qpos, torch.zeros(task.nv), task.start_qpos, task.start_qvel)
    assert bool(ratio <= task.spec.success_threshold) == on_shelf, float(ratio)


def test_throw_goal_is_beyond_the_fingers() -> None:
    """No finger pose reaches the goal box or the shelf, and the floor lies 1 m down: the box must be thrown."""
    task = cached_task("planar_hand_throw")
    m = task.mj_model
    d = mujoco.MjData(m)
    tip = m.geom("right_distal_geom")
    reach = -np.inf
    for proximal in np.linspace(*m.jnt_range[m.joint("right_proximal").id], 23):
        for distal in np.linspace(*m.jnt_range[m.joint("right_distal").id], 26):
            d.qpos[2:4] = proximal, distal
            mujoco.mj_kinematics(m, d)
            reach = max(reach, d.geom_xpos[tip.id, 0] + np.abs(d.geom_xmat[tip.id, 2]) * tip.size[1] + tip.size[0])
    (sx, _, _), (hx, _, _), (_, _, bz) = _shelf_and_box(m)
    goal_x = float(task.goal_qpos[task.object_qpos[0]])
    assert reach < sx - hx - 0.1, "a gap of more than 0.1 m between fingertip and shelf"
    assert reach < goal_x - bz - 0.1, "the lying goal box is out of reach"
    assert m.geom("floor").pos[2] <= -1.0


def test_planar_hand_follows_the_reference_task() -> None:
    """The box stands on the upward hand; the goal lifts it 0.1 m, shifts it 0.1 m and turns it over."""
    task = cached_task("planar_hand_flip")
    start, goal = task.start_qpos[task.object_qpos], task.goal_qpos[task.object_qpos]
    assert start.tolist() == pytest.approx([0.0, 0.2, 0.0])
    assert (goal - start).tolist() == pytest.approx([0.1, 0.1, math.pi], abs=1e-6)
    assert task.distance_weights[task.object_dofs].tolist() == pytest.approx([1.0, 1.0, math.pi / 2], abs=1e-4)
    assert task.spec.horizon == 80 and task.spec.planner.action_distribution == [1.0, 1.0, 2.0, 2.0]


def test_planar_hand_carries_the_box_at_rest_and_lifts_it() -> None:
    """Holding the start pose keeps the box on the hand; curling both fingers up lifts it."""
    task, sim = cached_task("planar_hand_flip"), cached_sim("planar_hand_flip", 2)
    curl = torch.tensor([[0.0, 0.0, 0.0, 0.0], [0.5, 0.0, 0.5, 0.0]])
    state = sim.default_state()
    for _ in range(3):
        out = sim.rollout(state, curl, 1)
        state = out.select("qpos", "qvel", "act", "setpoint")
    assert out["valid"].all()
    box_z = out["qpos"][:, task.object_qpos[1]]
    assert abs(float(box_z[0]) - 0.2) < 2e-3, "at rest on the hand"
    assert float(box_z[1]) > 0.22, "lifted by the curling fingers"
