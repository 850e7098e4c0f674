"""The simulator interface on both backends; the warp backend against the float64 mujoco backend."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from conftest import (
    BACKENDS,
    DEVICES,
    VARIANT_TASKS,
    cached_sim,
    cached_task,
    plain_mujoco_rollout,
    reference_sim,
    run_python,
    task_with_multi_step,
)

from jacta_warp.backends import make_sim
from jacta_warp.sim import BatchedSim
from jacta_warp.simulator import start_state

NWORLD = 6

# Tolerances of float32 MuJoCo Warp against float64 MuJoCo after 40-240 physics steps, for motions
# without contact-making impacts (resting and sustained pushing contact included). Measured errors
# are 1e-8..4e-7 (qpos) and 1e-7..3e-6 (qvel); the bounds leave two orders of margin for other CPUs.
QPOS_TOL = 1e-5
QVEL_TOL = 1e-4


def scenario(name: str, n: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Start states, actions and k with contact but no impacts: pushing, or fingers opening."""
    task = cached_task(name)
    state = start_state(task, n)
    mag = task.action_magnitude
    if name == "box_push_friction":
        state["qpos"][:, 0] = 0.28  # 2 cm behind the box: it is pushed during the action
        state["setpoint"][:, 0] = 0.28
        action = mag * (0.5 + 0.5 * torch.rand(n, 1))
    elif name == "box_push_2d_friction":
        state["qpos"][:, :2] = torch.tensor([0.28, 0.0])  # behind the box, pushing along +x
        state["setpoint"][:] = torch.tensor([0.28, 0.0])
        action = mag * torch.stack((0.5 + 0.5 * torch.rand(n), 0.2 * (torch.rand(n) - 0.5)), dim=1)
    elif name == "planar_hand_flip":  # the box rests on the palm; the outer finger links curl up, free of it
        action = mag * torch.rand(n, task.nu) * 0.7
        action[:, [0, 2]] = 0.0
    else:  # palm-down hands: fingers open away from the resting box
        action = -mag * torch.rand(n, task.nu) * 0.7
        if name == "floating_hand_quarter_turn":
            action[:, :2] = mag[:2] * (torch.rand(n, 2) - 0.5)
    k = torch.arange(n, dtype=torch.int32) % 3 + 1
    return state, action, k


@pytest.mark.parametrize("device", DEVICES)
@pytest.mark.parametrize("name", VARIANT_TASKS)
def test_warp_rollout_matches_the_float64_mujoco_backend(name: str, device: str) -> None:
    state, action, k = scenario(name, NWORLD)
    sim = cached_sim(name, NWORLD, device)
    out = sim.rollout(state.to(sim.device), action.to(sim.device), k.to(sim.device), record_steps=True).cpu()
    ref = reference_sim(name, NWORLD).rollout(state, action, k, record_steps=True)
    assert out["valid"].all() and ref["valid"].all()
    np.testing.assert_allclose(out["qpos"].numpy(), ref["qpos"].numpy(), atol=QPOS_TOL, rtol=0)
    np.testing.assert_allclose(out["qvel"].numpy(), ref["qvel"].numpy(), atol=QVEL_TOL, rtol=0)
    np.testing.assert_allclose(out["sensor"].numpy(), ref["sensor"].numpy(), atol=QPOS_TOL, rtol=0)
    recorded = torch.arange(int(k.max()))[None] < k[:, None]  # [n, k_max] steps inside each world's action
    for key in ("qpos", "setpoint", "sensor"):
        np.testing.assert_allclose(out["steps"][key][recorded], ref["steps"][key][recorded], atol=QPOS_TOL, rtol=0)
    assert (np.abs(ref["qpos"].numpy() - state["qpos"].numpy()).max()) > 0.01, "scenario must actually move"


@pytest.mark.parametrize("backend", BACKENDS)
def test_box_is_pushed_not_pulled(backend: str) -> None:
    state, action, k = scenario("box_push_friction", NWORLD)
    out = cached_sim("box_push_friction", NWORLD, backend=backend).rollout(state, action, k)
    assert (out["qpos"][:, 1] > 0.5 + 1e-3).all()
    state["qpos"][:, 0] = 0.28
    back = cached_sim("box_push_friction", NWORLD, backend=backend).rollout(state, -action, k)
    torch.testing.assert_close(back["qpos"][:, 1], torch.full((NWORLD,), 0.5), atol=1e-6, rtol=0)


@pytest.mark.parametrize("backend", BACKENDS)
def test_setpoint_and_recorded_steps_follow_first_order_hold(backend: str) -> None:
    state, action, k = scenario("box_push_friction", NWORLD)
    out = cached_sim("box_push_friction", NWORLD, backend=backend).rollout(state, action, k, record_steps=True)
    target = state["qpos"][:, :1] + action
    torch.testing.assert_close(out["setpoint"], target)
    steps = out["steps"]
    for w in range(NWORLD):
        kw = int(k[w])
        alphas = torch.arange(1, kw + 1) / kw
        expected = state["setpoint"][w] + alphas[:, None] * (target[w] - state["setpoint"][w])
        torch.testing.assert_close(steps["setpoint"][w, :kw], expected)
        torch.testing.assert_close(steps["qpos"][w, kw - 1], out["qpos"][w])
    # the recorded intermediate states agree with MuJoCo stopped at the same physics step
    loop = plain_mujoco_rollout(cached_task("box_push_friction"), state, action, k)
    recorded = torch.arange(3)[None] < k[:, None]
    np.testing.assert_allclose(steps["qpos"][recorded].numpy(), loop["steps_qpos"][recorded.numpy()], atol=QPOS_TOL)


@pytest.mark.parametrize("backend", BACKENDS)
def test_world_does_not_depend_on_other_worlds(backend: str) -> None:
    sim = cached_sim("planar_hand_flip", NWORLD, backend=backend)
    state, action, k = scenario("planar_hand_flip", NWORLD)
    first = sim.rollout(state, action, k)
    other_state, other_action = state.clone(), action.clone()
    other_action[1:] = (torch.rand(NWORLD - 1, 4) * 2 - 1) * cached_task("planar_hand_flip").action_magnitude
    other_state["qpos"][1:, :4] += 0.3 * torch.rand(NWORLD - 1, 4)
    k_other = k.clone()
    k_other[1:] = 3
    second = sim.rollout(other_state, other_action, k_other)
    torch.testing.assert_close(second["qpos"][0], first["qpos"][0], atol=1e-6, rtol=0)
    torch.testing.assert_close(second["qvel"][0], first["qvel"][0], atol=1e-5, rtol=0)


@pytest.mark.parametrize("backend", BACKENDS)
def test_mixed_k_equals_uniform_k(backend: str) -> None:
    sim = cached_sim("box_push_2d_friction", NWORLD, backend=backend)
    state, action, k = scenario("box_push_2d_friction", NWORLD)
    mixed = sim.rollout(state, action, k)
    for kk in (1, 2, 3):
        uniform = sim.rollout(state, action, kk)
        idx = k == kk
        torch.testing.assert_close(mixed["qpos"][idx], uniform["qpos"][idx], atol=1e-6, rtol=0)
        torch.testing.assert_close(mixed["sensor"][idx], uniform["sensor"][idx], atol=1e-6, rtol=0)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("poison", ["nan_qvel", "huge_qvel", "nan_action"])
def test_invalid_world_is_flagged_and_does_not_poison_others(poison: str, backend: str) -> None:
    sim = cached_sim("planar_hand_flip", NWORLD, backend=backend)
    state, action, k = scenario("planar_hand_flip", NWORLD)
    clean = sim.rollout(state, action, k)
    bad = 2
    if poison == "nan_qvel":
        state["qvel"][bad, 5] = float("nan")
    elif poison == "huge_qvel":
        state["qvel"][bad, 6] = 1e4
    else:
        action[bad, 0] = float("nan")
    out = sim.rollout(state, action, k, record_steps=True)
    assert not out["valid"][bad] and not out["steps"]["valid"][bad, : int(k[bad])].any()
    others = torch.arange(NWORLD) != bad
    assert out["valid"][others].all()
    torch.testing.assert_close(out["qpos"][others], clean["qpos"][others], atol=1e-6, rtol=0)
    assert torch.isfinite(sim.qpos).all() and torch.isfinite(sim.qvel).all(), "invalid worlds are reset"


def test_contact_capacity_overflow_is_flagged() -> None:
    task = cached_task("box_push_friction")
    sim = BatchedSim(task, 2, "cpu", nconmax=1, njmax=2)
    state, action, _ = scenario("box_push_friction", 2)
    out = sim.rollout(state, action, 3)
    assert not out["valid"].any()


@pytest.mark.parametrize("backend", BACKENDS)
def test_bad_shapes_are_clear_errors(backend: str) -> None:
    sim = cached_sim("box_push_friction", NWORLD, backend=backend)
    state, action, _ = scenario("box_push_friction", NWORLD)
    with pytest.raises(ValueError, match="action has shape"):
        sim.rollout(state, action[:3], 1)
    with pytest.raises(ValueError, match="k must lie in"):
        sim.rollout(state, action, 4)
    with pytest.raises(ValueError, match=r"state\['qpos'\] has shape"):
        sim.rollout(state[:2], action, 1)


@pytest.mark.parametrize("backend", BACKENDS)
def test_k_outside_its_bound_and_arguments_of_the_wrong_type_are_refused(backend: str) -> None:
    """A k_max below a world's k, or a masked start with k 0 or beyond max_action_steps, ran and returned the
    worlds' previous end states; a bool k was k = 1; a NumPy action, a float nworld and a task name were
    AttributeErrors or TypeErrors from deep inside."""
    sim = cached_sim("box_push_friction", NWORLD, backend=backend)
    state, action, _ = scenario("box_push_friction", NWORLD)
    three = torch.full((NWORLD,), 3, dtype=torch.int32)
    with pytest.raises(ValueError, match=r"k must lie in \[1, 1\], got \[3, 3\]"):
        sim.rollout(state, action, three, k_max=1)
    with pytest.raises(ValueError, match=r"k_max must lie in \[1, 3\], got 7"):
        sim.rollout(state, action, three, k_max=7)
    everywhere = torch.ones(NWORLD, dtype=torch.bool)
    for bad in (0, 7):
        with pytest.raises(ValueError, match=rf"k must lie in \[1, 3\], got \[{bad}, {bad}\]"):
            sim.start(state, action, torch.full((NWORLD,), bad, dtype=torch.int32), everywhere)
    sim.start(state, action, torch.tensor([0, 1, 2, 3, 1, 2], dtype=torch.int32), torch.arange(NWORLD) > 0)  # ignored
    with pytest.raises(ValueError, match=r"k must be an int tensor of shape \[6\], got torch.bool"):
        sim.rollout(state, action, everywhere)
    with pytest.raises(ValueError, match=r"k must be an int or an int tensor of shape \[6\], got bool True"):
        sim.rollout(state, action, True)
    with pytest.raises(TypeError, match=r"action must be a torch.Tensor \[6, 1\], got ndarray"):
        sim.rollout(state, action.numpy(), 1)
    with pytest.raises(ValueError, match=r"nworld must be an integer >= 1, got 2.0"):
        make_sim(sim.task, 2.0, "cpu", backend)
    with pytest.raises(TypeError, match=r"task must be a Task \(jacta_warp.load_task\), got str"):
        make_sim("box_push_friction", 2, "cpu", backend)


@pytest.mark.parametrize("backend", BACKENDS)
def test_the_penetration_of_a_non_finite_pose_is_inf(backend: str) -> None:
    """Was 0 (warp) or 0.2 m (mujoco, box_push_2d): a NaN pose could pass a goal sampler's penetration bound."""
    sim = cached_sim("box_push_friction", 2, backend=backend)
    qpos = start_state(sim.task, 2)["qpos"]
    qpos[1, 1] = float("nan")
    depth = sim.penetration(qpos)
    assert depth[1] == torch.inf and 0.0 <= float(depth[0]) < 1e-3


@pytest.mark.parametrize("backend", BACKENDS)
def test_get_and_set_subsets_of_worlds(backend: str) -> None:
    sim = cached_sim("box_push_friction", 4, backend=backend)
    sim.reset()
    part = sim.get_state(torch.tensor([1, 3]))
    part["qpos"][:, 1] = torch.tensor([0.9, 1.1])
    sim.set_state(part, torch.tensor([1, 3]))
    torch.testing.assert_close(sim.qpos[:, 1], torch.tensor([0.5, 0.9, 0.5, 1.1]))
    mask = torch.tensor([True, False, False, True])
    torch.testing.assert_close(sim.get_state(mask)["qpos"][:, 1], torch.tensor([0.5, 1.1]))


@pytest.mark.parametrize("backend", BACKENDS)
def test_restarting_finished_worlds_gives_the_same_result_as_a_fresh_rollout(backend: str) -> None:
    """Continuous batching: a world restarted mid-batch computes what a fresh rollout computes."""
    sim = cached_sim("box_push_2d_friction", NWORLD, backend=backend)
    state, action, _ = scenario("box_push_2d_friction", NWORLD)
    k = torch.tensor([1, 3, 2, 1, 3, 2], dtype=torch.int32)
    sim.start(state, action, k)
    sim.advance()
    done = sim.finished()
    assert done.tolist() == (k == 1).tolist()
    first = sim.end_state()
    second_action = -0.5 * action
    second_k = torch.full((NWORLD,), 2, dtype=torch.int32)
    restart_state = first.select("qpos", "qvel", "act", "setpoint")
    sim.start(restart_state, second_action, second_k, mask=done)
    sim.advance(2)
    assert sim.finished().all()
    out = sim.end_state()
    fresh_first = sim.rollout(state, action, k)
    fresh_second = sim.rollout(restart_state, second_action, second_k)
    torch.testing.assert_close(out["qpos"][done], fresh_second["qpos"][done], atol=1e-6, rtol=0)
    torch.testing.assert_close(out["qpos"][~done], fresh_first["qpos"][~done], atol=1e-6, rtol=0)


@pytest.mark.parametrize("multi_step", ["ramp", "retarget"])
@pytest.mark.parametrize("backend", BACKENDS)
def test_snapshot_resumes_mid_action_exactly(backend: str, multi_step: str) -> None:
    sim = make_sim(task_with_multi_step("planar_hand_flip", multi_step), NWORLD, "cpu", backend)
    state, action, k = scenario("planar_hand_flip", NWORLD)
    sim.start(state, action, k)
    sim.advance()
    saved = sim.snapshot()
    sim.advance(2)
    expected = sim.end_state()
    sim.start(start_state(cached_task("planar_hand_flip"), NWORLD), -action, 1)  # overwrite everything
    sim.advance()
    sim.restore(saved)
    sim.advance(2)
    assert (sim.end_state() == expected).all()


@pytest.mark.parametrize("verbose", ["", "1"])
def test_warp_module_lines_are_quiet_unless_asked_for(verbose: str) -> None:
    code = "from jacta_rl.env import JactaEnv; JactaEnv('box_push', 2, backend='warp').rollout(2)"
    done = run_python(code, {"JACTA_WARP_VERBOSE": verbose})
    assert done.returncode == 0, done.stderr
    printed = done.stdout + done.stderr
    assert ("Module " in printed) == bool(verbose), printed[-2000:]
