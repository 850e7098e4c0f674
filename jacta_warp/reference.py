"""The reference implementation's view of an action step on plain MuJoCo, for tests and benchmarks.

``foh_controls`` lays out the first-order-hold controls of one action for a plain ``mj_step`` loop
(the tests' independent oracle of the mujoco backend, the benchmark's sequential baseline);
``one_step_transition`` and ``chained_one_step_jacobian`` are the reference's one-step linearisation
and its approximation of the action-step Jacobian, which the benchmark compares with the exact one.
"""

from __future__ import annotations

import mujoco
import numpy as np

from jacta_warp.task import Task


def foh_controls(task: Task, qpos: np.ndarray, setpoint: np.ndarray, action: np.ndarray, k: int) -> np.ndarray:
    """Physics-step controls of one action: [B, nq], [B, nu], [B, nu] -> [B, k * physics_steps_per_action, nu]."""
    lower, upper = task.ctrl_lower.double().numpy(), task.ctrl_upper.double().numpy()
    target = np.clip(qpos[:, task.robot_qpos.numpy()] + action, lower, upper)
    n_control = k * task.control_steps
    alpha = np.arange(1, n_control + 1, dtype=np.float64) / n_control
    ctrl = setpoint[:, None, :] + alpha[None, :, None] * (target - setpoint)[:, None, :]
    ctrl_model = np.zeros((*ctrl.shape[:2], task.mj_model.nu))
    ctrl_model[..., task.actuators.numpy()] = ctrl
    return np.repeat(ctrl_model, task.control_substeps, axis=1)


def one_step_transition(task: Task, data: mujoco.MjData, eps: float, centred: bool) -> tuple[np.ndarray, np.ndarray]:
    """``mjd_transitionFD`` at ``data``: A [2nv+na, 2nv+na], B [2nv+na, nu] of one physics step."""
    m = task.mj_model
    nx = 2 * m.nv + m.na
    a, b = np.zeros((nx, nx)), np.zeros((nx, m.nu))
    mujoco.mjd_transitionFD(m, data, eps, centred, a, b, None, None)
    return a, b


def chained_one_step_jacobian(task: Task, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The reference's approximation of the action-step Jacobian from one linearisation at the start.

    With x_{t+1} ≈ A x_t + B u_t and the first-order-hold ramp ∂u_t/∂a = α_t = t / n_c (held over
    control_substeps physics steps), ∂x_N/∂a ≈ Σ_t A^{N-1-t} B α_t over the N physics steps of one
    base action step. Returns [2nv+na, nu] in actuator order of the task's action.
    """
    n_physics = task.physics_steps_per_action
    alpha = np.repeat(np.arange(1, task.control_steps + 1) / task.control_steps, task.control_substeps)
    jac = np.zeros_like(b)
    for t in range(n_physics):
        jac = a @ jac + b * alpha[t]
    return jac[:, task.actuators.numpy()]
