"""The same action step on plain MuJoCo (float64, CPU threads): ground truth for tests, baseline for benchmarks.

``BatchedSim.rollout`` must agree with ``mujoco_action_step`` within float32 tolerance. Because the
first-order-hold reference depends only on the start state, the control sequence of a whole action
is known in advance and ``mujoco.rollout`` can run it open loop on all cores, which is how a user of
plain MuJoCo would batch this work.
"""

from __future__ import annotations

import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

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


class MujocoActionStep:
    """Batched action steps on plain MuJoCo with a persistent thread pool (``nthread`` 0: calling thread)."""

    def __init__(self, task: Task, nthread: int = 0):
        self.task = task
        self.nthread = nthread
        self._pool = mj_rollout.Rollout(nthread=nthread)
        self._datas = [mujoco.MjData(task.mj_model) for _ in range(max(nthread, 1))]
        m = task.mj_model
        self._spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        self._nstate = mujoco.mj_stateSize(m, self._spec)
        self._template = np.zeros(self._nstate)
        mujoco.mj_getState(m, self._datas[0], self._template, self._spec)
        # FULLPHYSICS is TIME, QPOS, QVEL, ACT, ... in mjtState bit order.
        self._qpos = slice(1, 1 + m.nq)
        self._qvel = slice(self._qpos.stop, self._qpos.stop + m.nv)
        self._act = slice(self._qvel.stop, self._qvel.stop + m.na)

    def close(self) -> None:
        self._pool.close()

    def __call__(
        self,
        qpos: np.ndarray,
        qvel: np.ndarray,
        act: np.ndarray,
        setpoint: np.ndarray,
        action: np.ndarray,
        k: int,
        *,
        all_steps: bool = False,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Run one action of ``k`` base steps from each of B states.

        Returns qpos [B, nq], qvel [B, nv], act [B, na] at the end, or with ``all_steps`` at every
        physics step ([B, n_physics, ...]).
        """
        b = qpos.shape[0]
        state0 = np.tile(self._template, (b, 1))
        state0[:, 0] = 0.0
        state0[:, self._qpos] = qpos
        state0[:, self._qvel] = qvel
        state0[:, self._act] = act
        ctrl = foh_controls(self.task, qpos, setpoint, action, k)
        states, _ = self._pool.rollout(
            self.task.mj_model,
            self._datas,
            state0,
            ctrl,
            initial_warmstart=np.zeros((b, self.task.nv)),
        )
        if not all_steps:
            states = states[:, -1]
        return states[..., self._qpos], states[..., self._qvel], states[..., self._act]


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
