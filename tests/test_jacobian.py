"""Action-step Jacobians from perturbation worlds: warp against the float64 mujoco backend, that against
finite differences of a plain mj_step loop."""

from __future__ import annotations

import shutil
from pathlib import Path

import mujoco
import numpy as np
import pytest
import torch
import yaml
from conftest import DEVICES, VARIANT_TASKS, cached_task, plain_mujoco_rollout, reference_sim

from jacta_warp.jacobian import DEFAULT_EPS, control_jacobian, expand_for_jacobian, worlds_per_node
from jacta_warp.reference import one_step_transition
from jacta_warp.sim import BatchedSim
from jacta_warp.simulator import start_state
from jacta_warp.state import state_difference
from jacta_warp.task import Task, load_task

# Relative error bound (max |ΔB| / max |B|) of float32 MuJoCo Warp against float64 MuJoCo with the
# same eps, over a whole 0.4 s action (40-80 physics steps). Rounding in float32 is ~1e-7 |s| / eps
# per entry, amplified by the dynamics; measured 4e-5 to 3.3e-4 across the four planar tasks.
REL_TOL = 2e-3
REL_TOL_FLOAT64 = 1e-5
"""The float64 mujoco backend against a plain mj_step loop: the same arithmetic but for the solver's warm
start at the first step (each base step starts from zero there)."""


def nodes(name: str, n: int):
    task = cached_task(name)
    state = start_state(task, n)
    if name == "box_push_friction":
        state["qpos"][:, 0] = 0.3  # pusher touching the box
        state["setpoint"][:, 0] = 0.3
        action = torch.full((n, 1), 0.2) + 0.05 * torch.rand(n, 1)
    elif name == "box_push_2d_friction":
        state["qpos"][:, :2] = torch.tensor([0.3, 0.0])
        state["setpoint"][:] = torch.tensor([0.3, 0.0])
        action = torch.stack((0.2 + 0.05 * torch.rand(n), 0.02 * (torch.rand(n) - 0.5)), dim=1)
    elif name == "planar_hand_flip":  # the outer finger links curl up beside the box resting on the palm
        action = task.action_magnitude * (0.2 + 0.3 * torch.rand(n, task.nu))
        action[:, [0, 2]] = 0.0
    else:  # free finger motion above a resting box
        action = -task.action_magnitude * (0.2 + 0.3 * torch.rand(n, task.nu))
    return task, state, action, torch.ones(n, dtype=torch.int32)


def loop_jacobian(task: Task, state, action, eps: float) -> tuple[np.ndarray, np.ndarray]:
    """Forward differences of a plain float64 mj_step loop (k = 1): B [N, 2nv, nu], dsensor [N, ns, nu]."""
    k = torch.ones(action.shape[0], dtype=torch.int32)
    base = plain_mujoco_rollout(task, state, action.double(), k)
    b = np.zeros((action.shape[0], 2 * task.nv, task.nu))
    ds = np.zeros((action.shape[0], task.n_sensors, task.nu))
    for i in range(task.nu):
        plus = action.double().clone()
        plus[:, i] += eps
        out = plain_mujoco_rollout(task, state, plus, k)
        diff = state_difference(
            task.layout, *map(torch.from_numpy, (out["qpos"], out["qvel"], base["qpos"], base["qvel"]))
        )
        b[:, :, i] = diff.numpy() / eps
        ds[:, :, i] = (out["sensor"] - base["sensor"]) / eps
    return b, ds


def assert_jacobians_close(jac, b_ref: np.ndarray, ds_ref: np.ndarray, rel_tol: float) -> None:
    scale = np.abs(b_ref).max()
    assert scale > 0.1, "the action must move the state"
    assert np.abs(jac["B"].numpy() - b_ref).max() <= rel_tol * scale
    ds_scale = max(np.abs(ds_ref).max(), 1e-3)
    assert np.abs(jac["dsensor"].numpy() - ds_ref).max() <= rel_tol * ds_scale + rel_tol / 2


@pytest.mark.parametrize("device", DEVICES)
@pytest.mark.parametrize("name", VARIANT_TASKS)
def test_warp_action_step_jacobian_matches_the_float64_mujoco_backend(name: str, device: str) -> None:
    n = 2
    task, state, action, k = nodes(name, n)
    sim = BatchedSim(task, n * worlds_per_node(task.nu, False), device)
    jac = control_jacobian(sim, state.to(sim.device), action.to(sim.device), k.to(sim.device)).cpu()
    ref = control_jacobian(reference_sim(name, n * worlds_per_node(task.nu, False)), state, action, k)
    assert jac["valid"].all() and ref["valid"].all()
    assert_jacobians_close(jac, ref["B"].numpy(), ref["dsensor"].numpy(), REL_TOL)


@pytest.mark.parametrize("name", VARIANT_TASKS)
def test_mujoco_action_step_jacobian_matches_a_plain_mj_step_loop(name: str) -> None:
    n = 2
    task, state, action, k = nodes(name, n)
    jac = control_jacobian(reference_sim(name, n * worlds_per_node(task.nu, False)), state, action, k)
    b64, ds64 = loop_jacobian(task, state, action, DEFAULT_EPS)
    assert jac["valid"].all() and jac["B"].dtype == torch.float64
    assert_jacobians_close(jac, b64, ds64, REL_TOL_FLOAT64)


def test_centred_jacobian_agrees_with_forward_on_smooth_motion() -> None:
    """Fingers opening in free space (palm-down hand): no joint limit or contact within ±eps."""
    task, state, action, k = nodes("planar_hand_rotate_90", 1)
    forward = control_jacobian(BatchedSim(task, 1 + task.nu, "cpu"), state, action, k)
    centred = control_jacobian(BatchedSim(task, 1 + 2 * task.nu, "cpu"), state, action, k, centred=True)
    scale = forward["B"].abs().max()
    assert (forward["B"] - centred["B"]).abs().max() <= 5e-3 * scale


def test_one_physics_step_matches_mjd_transition_fd(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """With Δt_a equal to the physics step, B is mjd_transitionFD's ∂x_next/∂ctrl."""
    source = load_task("box_push_friction").folder
    folder = tmp_path / "box_push_one_step"
    shutil.copytree(source, folder)
    spec = yaml.safe_load((folder / "task.yaml").read_text())
    spec["action"]["time_step"] = 0.01
    (folder / "task.yaml").write_text(yaml.safe_dump(spec))
    monkeypatch.setenv("JACTA_ENVS", str(tmp_path))
    task = load_task("box_push_one_step")
    assert task.physics_steps_per_action == 1
    state = start_state(task, 1)
    state["qpos"][:, 0] = 0.3
    state["setpoint"][:, 0] = 0.3
    action = torch.tensor([[0.1]])
    eps = 1e-2  # one step moves q by only dt² kp eps / m: a larger eps keeps float32 rounding small
    jac = control_jacobian(BatchedSim(task, 2, "cpu"), state, action, torch.ones(1, dtype=torch.int32), eps=eps)
    d = mujoco.MjData(task.mj_model)
    d.qpos[:] = state["qpos"][0].double().numpy()
    d.ctrl[:] = (state["qpos"][0, :1] + action[0]).double().numpy()
    _, b = one_step_transition(task, d, eps=1e-6, centred=True)
    b_ref = b[: 2 * task.nv, task.actuators.numpy()]
    np.testing.assert_allclose(jac["B"][0].numpy(), b_ref, atol=2e-3 * np.abs(b_ref).max())


def test_expand_for_jacobian_layout() -> None:
    task = cached_task("box_push_2d_friction")
    state = start_state(task, 3)
    action = torch.arange(6.0).reshape(3, 2)
    states, actions, ks = expand_for_jacobian(state, action, torch.tensor([1, 2, 3]), eps=0.5, centred=True)
    assert states.batch_size == torch.Size([15]) and ks.tolist() == [1] * 5 + [2] * 5 + [3] * 5
    expected_node1 = torch.tensor([[2.0, 3.0], [2.5, 3.0], [2.0, 3.5], [1.5, 3.0], [2.0, 2.5]])
    torch.testing.assert_close(actions[5:10], expected_node1)


def test_wrong_world_count_is_a_clear_error() -> None:
    task, state, action, k = nodes("box_push_friction", 2)
    with pytest.raises(ValueError, match="needs 4 worlds"):
        control_jacobian(BatchedSim(task, 3, "cpu"), state, action, k)


def test_nodes_that_disagree_and_a_step_that_is_not_positive_are_clear_errors() -> None:
    """A state of 3 nodes for 2 actions was tensordict's "Incompatible expanded shape", an int k an
    AttributeError, and eps = 0 (or NaN) came back as non-finite Jacobians without a word."""
    task = cached_task("box_push_2d_friction")
    action, k = torch.zeros(2, 2), torch.ones(2, dtype=torch.int64)
    with pytest.raises(ValueError, match=r"state is for \[3\] nodes, action for \[2\]"):
        expand_for_jacobian(start_state(task, 3), action, k)
    with pytest.raises(ValueError, match=r"k must be an int or a tensor \[2\] \(one per node of action\), got \[3\]"):
        expand_for_jacobian(start_state(task, 2), action, torch.ones(3, dtype=torch.int64))
    for eps in (0.0, -1e-3, float("nan")):
        with pytest.raises(ValueError, match=r"eps must be a finite number > 0"):
            expand_for_jacobian(start_state(task, 2), action, k, eps=eps)
    _, _, ks = expand_for_jacobian(start_state(task, 2), action, 2)
    assert ks.tolist() == [2] * 6
