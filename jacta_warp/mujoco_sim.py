"""MujocoSim: the ``Simulator`` interface on MuJoCo's own threaded C rollout (float64, CPU).

Every base step is one ``mujoco.rollout.Rollout`` call (a thread pool kept for the simulator's
life) over the worlds still inside their action, with their controls precomputed as one
``[n, nstep, nu]`` array: the first-order-hold reference of ``jacta_warp.simulator``, updated every
``control_substeps`` physics steps. Worlds whose action has ended are not stepped (their end state
stays recorded until they start the next one).

The rollout runs a copy of the task's model compiled from the same MJCF with sensors added and
nothing else changed: a ``framepos`` sensor on every proximity site, read from the rollout's own
sensor output, and one contact sensor (the smallest contact distance) for ``penetration``. MuJoCo
evaluates sensors before it integrates a step, so each call runs one physics step past the base
step, whose sensors are those of the base step's end state.

Validity: after every reference update a world must be finite and inside the task's sanity bounds.
MuJoCo's own checks (``mj_checkPos/Vel/Acc``) reset a diverging world to ``qpos0`` and warn, and the
rollout then stops stepping it, so its time falls behind: such a world is flagged invalid, as is one
that fails the bounds, and it is put back to its start state. MuJoCo's warning text is not printed
(the ``valid`` flag reports it, as the warp backend reports contact overflow).

Each call starts from a zero warm start (``qacc_warmstart``, which MuJoCo's rollout takes per call),
where MuJoCo Warp carries it across the base steps of one action. The solver converges either way
(tolerance 1e-8); the difference this makes after three base steps measured 0 (box_push_friction) to
2e-7 (allegro_hand) in qpos, far inside float32 tolerance.
"""

from __future__ import annotations

import ctypes
import os
import weakref
from collections.abc import Iterator
from contextlib import contextmanager

import mujoco
import numpy as np
import torch
from mujoco import rollout as mj_rollout
from tensordict import TensorDict

from jacta_warp.simulator import Simulator, action_start, device_type, resolve_device, retarget
from jacta_warp.task import Task

_FULL = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
_BLOCK_BYTES = 64 << 20
"""Largest rollout output (states and sensors, float64) of one call; more worlds run in blocks."""


def default_threads() -> int:
    """Cores this process may use, shared among the processes of one host under torchrun."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    return max(cores // max(int(os.environ.get("LOCAL_WORLD_SIZE", "1")), 1), 1)


def sensing_model(task: Task) -> mujoco.MjModel:
    """The task's MJCF compiled again with a framepos sensor per proximity site (in ``sorted`` site id
    order) and one contact sensor (the smallest distance over all contacts, 0 without contact),
    appended after the model's own sensors."""
    path = task.folder / task.spec.model
    spec = mujoco.MjSpec.from_file(str(path))
    for site in sorted(set(task.sensor_sites.flatten().tolist())):
        name = task.mj_model.site(site).name
        spec.add_sensor(type=mujoco.mjtSensor.mjSENS_FRAMEPOS, objtype=mujoco.mjtObj.mjOBJ_SITE, objname=name)
    contact = spec.add_sensor(type=mujoco.mjtSensor.mjSENS_CONTACT)
    contact.intprm[0] = 1 << int(mujoco.mjtConDataField.mjCONDATA_DIST)  # data="dist"
    contact.intprm[1] = 1  # reduce="mindist"
    contact.intprm[2] = 1  # num=1
    model = spec.compile()
    if not _same_dynamics(task.mj_model, model):
        raise ValueError(
            f"{path} no longer compiles to task {task.name!r}'s model (was the file or the loaded model changed "
            "after load_task?): the mujoco backend recompiles it to add its sensors; load the task again"
        )
    return model


def _same_dynamics(a: mujoco.MjModel, b: mujoco.MjModel, steps: int = 5) -> bool:
    """Both models step the same state bit for bit (a guard that nothing but sensors differs)."""
    if (a.nq, a.nv, a.nu, a.na, a.nbody, a.ngeom) != (b.nq, b.nv, b.nu, b.na, b.nbody, b.ngeom):
        return False
    datas = [mujoco.MjData(a), mujoco.MjData(b)]
    for model, data in zip((a, b), datas, strict=True):
        data.ctrl[:] = model.actuator_ctrlrange.mean(axis=1)
        for _ in range(steps):
            mujoco.mj_step(model, data)
    return bool(np.array_equal(datas[0].qpos, datas[1].qpos) and np.array_equal(datas[0].qvel, datas[1].qvel))


def _ignore(message: str) -> None:
    """A MuJoCo warning handler that drops the message."""


@contextmanager
def _without_mujoco_warnings() -> Iterator[None]:
    """MuJoCo's warnings dropped for the duration (its instability resets are reported through ``valid``)."""
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(_ignore)
    try:
        yield
    finally:
        mujoco.set_mju_user_warning(previous)


_POOL_OWNERS: weakref.WeakSet[MujocoSim] = weakref.WeakSet()
"""Every simulator of this process holding a rollout thread pool, garbage not yet collected included."""


def _keep_inherited_pools() -> None:
    """Runs in the child of ``os.fork`` (a ``fork`` ParallelEnv worker, a multiprocessing pool): the parent's pool
    threads do not exist there, and a ``Rollout``'s destructor joins them, which hangs or crashes the child
    (measured: a child's ``gc.collect()`` over a dropped simulator never returned). Each inherited pool gets one
    reference that is never released, so it is never destroyed in the child, and its simulator starts a new
    pool at its next rollout."""
    for sim in list(_POOL_OWNERS):
        if sim._pool is not None:
            ctypes.pythonapi.Py_IncRef(ctypes.py_object(sim._pool))
            sim._pool = None


os.register_at_fork(after_in_child=_keep_inherited_pools)


class MujocoSim(Simulator):
    """``nworld`` plain-MuJoCo worlds of one task on the CPU threads (see ``Simulator`` and the module).

    Args:
        task: the task whose model is simulated.
        nworld: number of worlds.
        device: ``"cpu"`` (or ``None``/``"auto"`` on a machine without CUDA).
        max_action_steps: largest ``k`` a rollout accepts (the planner's k_max).
        nthread: rollout threads (0: the calling thread); default all cores of this process.
        dtype: dtype of the tensors handed out (the simulation itself is float64).
    """

    backend = "mujoco"

    def __init__(
        self,
        task: Task,
        nworld: int,
        device: str | torch.device | None = "cpu",
        *,
        max_action_steps: int = 3,
        nthread: int | None = None,
        dtype: torch.dtype = torch.float32,
    ):
        if device_type(device) != "cpu":
            raise ValueError(f"the mujoco backend runs on the CPU, not {device}: use backend=warp (or auto) there")
        device = resolve_device(device)
        if dtype not in (torch.float32, torch.float64):
            raise ValueError(f"dtype must be torch.float32 or torch.float64, got {dtype}")
        super().__init__(task, nworld, device, max_action_steps)
        self.nthread = default_threads() if nthread is None else nthread
        if self.nthread < 0:
            raise ValueError(f"nthread must be >= 0, got {self.nthread}")
        self.dtype = dtype
        self.model = sensing_model(task)
        m = self.model
        self._pool: mj_rollout.Rollout | None = mj_rollout.Rollout(nthread=self.nthread)
        _POOL_OWNERS.add(self)
        self._datas = [mujoco.MjData(m) for _ in range(max(self.nthread, 1))]

        nq, nv, na, nu, ns = task.nq, task.nv, m.na, task.nu, task.n_sensors
        self._substeps, self._updates = task.control_substeps, task.control_steps
        self._nstep = task.physics_steps_per_action + 1  # + the step whose sensors are the end state's
        offset = [mujoco.mj_stateSize(m, _FULL & (bit - 1)) for bit in (2, 4, 8)]  # before qpos, qvel, act
        self._qpos_at = slice(offset[0], offset[0] + nq)
        self._qvel_at = slice(offset[1], offset[1] + nv)
        self._act_at = slice(offset[2], offset[2] + na)
        nstate = mujoco.mj_stateSize(m, _FULL)
        template = np.zeros(nstate)
        mujoco.mj_getState(m, self._datas[0], template, _FULL)  # time 0, default history and plugin state
        sites = sorted(set(task.sensor_sites.flatten().tolist()))
        first = task.mj_model.nsensordata
        self._site_columns = slice(first, first + 3 * len(sites))
        self._contact_column = first + 3 * len(sites)
        self._nsites = len(sites)
        pairs = [[sites.index(s) for s in pair] for pair in task.sensor_sites.tolist()]
        self._pairs = torch.tensor(pairs, dtype=torch.long).reshape(ns, 2)  # [ns, 2] rows of the site sensors
        self._actuator_order = torch.argsort(task.actuators)  # action order -> model actuator order
        # the end of every reference update: where validity is checked
        self._checks = torch.arange(1, self._updates + 1) * self._substeps - 1
        self._end_time = self._nstep * m.opt.timestep

        per_world = 8 * (self._nstep * (nstate + m.nsensordata + m.nu) + nstate)
        self._block = max(1, min(nworld, _BLOCK_BYTES // per_world))
        b = self._block
        self._state0 = np.tile(template, (b, 1))
        self._ctrl = np.zeros((b, self._nstep, m.nu))
        self._states = np.zeros((b, self._nstep, nstate))
        self._sensors = np.zeros((b, self._nstep, m.nsensordata))

        f64, i64 = torch.float64, torch.int64

        def zeros(*shape: int, dtype: torch.dtype = f64) -> torch.Tensor:
            return torch.zeros(shape, dtype=dtype)

        self._qpos, self._qvel, self._act = zeros(nworld, nq), zeros(nworld, nv), zeros(nworld, na)
        self.setpoint = zeros(nworld, nu, dtype=dtype)
        self._count, self._total, self._k = zeros(nworld, dtype=i64), zeros(nworld, dtype=i64), zeros(nworld, dtype=i64)
        self._from, self._to, self._action = zeros(nworld, nu), zeros(nworld, nu), zeros(nworld, nu)
        self._qpos_start, self._qvel_start, self._act_start = zeros(nworld, nq), zeros(nworld, nv), zeros(nworld, na)
        self._valid = zeros(nworld, dtype=torch.bool)
        self._end_qpos, self._end_qvel, self._end_act = zeros(nworld, nq), zeros(nworld, nv), zeros(nworld, na)
        self._end_sensor = zeros(nworld, ns)
        kcap = max_action_steps
        self._steps = {
            "qpos": zeros(nworld, kcap, nq),
            "qvel": zeros(nworld, kcap, nv),
            "act": zeros(nworld, kcap, na),
            "setpoint": zeros(nworld, kcap, nu),
            "sensor": zeros(nworld, kcap, ns),
            "valid": zeros(nworld, kcap, dtype=torch.bool),
        }
        self.reset()

    # ------------------------------------------------------------------------- state access
    @property
    def qpos(self) -> torch.Tensor:
        """[nworld, nq] current joint positions (a copy unless dtype is float64)."""
        return self._qpos.to(self.dtype)

    @property
    def qvel(self) -> torch.Tensor:
        """[nworld, nv] current joint velocities."""
        return self._qvel.to(self.dtype)

    @property
    def act(self) -> torch.Tensor:
        """[nworld, na] current actuator activations."""
        return self._act.to(self.dtype)

    def _write_state(self, state: TensorDict, index: torch.Tensor | slice) -> None:
        self._qpos[index] = state["qpos"].to(torch.float64)
        self._qvel[index] = state["qvel"].to(torch.float64)
        self._act[index] = state["act"].to(torch.float64)

    def _recorded_steps(self, k_max: int) -> TensorDict:
        steps = {
            key: value[:, :k_max].to(self.dtype if value.is_floating_point() else torch.bool, copy=True)
            for key, value in self._steps.items()
        }
        return TensorDict(steps, batch_size=[self.nworld, k_max], device=self.device)

    # ------------------------------------------------------------------------- continuous batching
    def _begin(self, state: TensorDict, action: torch.Tensor, k: torch.Tensor, mask: torch.Tensor | None) -> None:
        begin = action_start(self.task, state, action, torch.float64)
        k = k.long()
        rows = None if mask is None else torch.nonzero(mask).flatten()

        def put(buffer: torch.Tensor, value: torch.Tensor) -> None:
            if rows is None:
                buffer.copy_(value)
            else:
                buffer.index_copy_(0, rows, value.index_select(0, rows))

        for buffer, value in (
            (self._qpos, begin.qpos),
            (self._qvel, begin.qvel),
            (self._act, begin.act),
            (self._qpos_start, begin.qpos),
            (self._qvel_start, begin.qvel),
            (self._act_start, begin.act),
            (self._from, begin.setpoint_from),
            (self._to, begin.setpoint_to),
            (self._action, action.to(torch.float64)),
            (self._k, k),
            (self._total, k * self._updates),
            (self._count, torch.zeros_like(k)),
            (self._valid, begin.commanded),
        ):
            put(buffer, value)

    def advance(self, base_steps: int = 1) -> None:
        """Run every world for ``base_steps`` base action steps (one rollout call per block of worlds each)."""
        for _ in range(base_steps):
            if self.retargets:
                retarget(
                    self.task, self._qpos, self._action, self._from, self._to, self._count, self._total, self._valid
                )
            running = torch.nonzero(self._count < self._total).flatten()
            for start in range(0, running.numel(), self._block):
                self._base_step(running[start : start + self._block])

    def finished(self) -> torch.Tensor:
        return self._count >= self._total

    def end_state(self) -> TensorDict:
        out = TensorDict(
            {
                "qpos": self._end_qpos.to(self.dtype, copy=True),
                "qvel": self._end_qvel.to(self.dtype, copy=True),
                "act": self._end_act.to(self.dtype, copy=True),
                "setpoint": self._to.to(self.dtype, copy=True),
                "sensor": self._end_sensor.to(self.dtype, copy=True),
                "valid": self._valid.clone(),
            },
            batch_size=[self.nworld],
            device=self.device,
        )
        self.setpoint.copy_(out["setpoint"])
        return out

    def _penetration(self, qpos: torch.Tensor) -> torch.Tensor:
        """[nworld] deepest contact penetration (m, >= 0) of each world posed at ``qpos`` [nworld, nq], at
        rest; the worlds' own state is left as it is."""
        n, m = self.nworld, self.model
        state0 = np.repeat(self._state0[:1], n, axis=0)
        state0[:, self._qpos_at] = qpos.to(torch.float64).numpy()
        state0[:, self._qvel_at] = 0.0
        state0[:, self._act_at] = 0.0
        sensors = np.zeros((n, 1, m.nsensordata))
        self._run(state0, np.zeros((n, 1, m.nu)), np.zeros((n, 1, state0.shape[1])), sensors)
        depth = torch.from_numpy(-sensors[:, 0, self._contact_column]).clamp_min(0.0)
        return depth.to(self.dtype)

    def _buffers(self) -> dict[str, torch.Tensor]:
        """The tensors ``snapshot`` copies, by snapshot key."""
        return {
            "control_count": self._count,
            "control_total": self._total,
            "action_steps": self._k,
            "setpoint_from": self._from,
            "setpoint_to": self._to,
            "action": self._action,
            "qpos_start": self._qpos_start,
            "qvel_start": self._qvel_start,
            "act_start": self._act_start,
            "valid": self._valid,
            "end_qpos": self._end_qpos,
            "end_qvel": self._end_qvel,
            "end_act": self._end_act,
            "end_sensor": self._end_sensor,
            "qpos": self._qpos,
            "qvel": self._qvel,
            "act": self._act,
        }

    def snapshot(self) -> TensorDict:
        data = {key: value.clone() for key, value in self._buffers().items()}
        return TensorDict(data, batch_size=[self.nworld], device=self.device)

    def restore(self, snapshot: TensorDict) -> None:
        buffers = self._buffers()
        self._check_snapshot(snapshot, tuple(buffers))
        for key, buffer in buffers.items():
            buffer.copy_(snapshot[key])

    # ------------------------------------------------------------------------- one base step
    def _base_step(self, worlds: torch.Tensor) -> None:
        """One base step of the running ``worlds`` [n] (ascending indices, at most one block)."""
        n, nphys = worlds.numel(), self._nstep - 1
        first, last = int(worlds[0]), int(worlds[-1])
        # a contiguous block (every world of an env step, most planner ticks) is read and written through views
        at = slice(first, last + 1) if last - first + 1 == n else worlds
        count, total = self._count[at], self._total[at]
        start, end = self._from[at], self._to[at]
        # reference updates count + 1 .. count + n_c of the world's k n_c, each held for control_substeps steps
        alpha = (count[:, None] + torch.arange(1, self._updates + 1, dtype=torch.float64)) / total[:, None]
        reference = start[:, None] + alpha[..., None] * (end - start)[:, None]  # [n, n_c, nu]
        ctrl = torch.from_numpy(self._ctrl[:n])
        ctrl[:, :nphys] = reference[..., self._actuator_order].repeat_interleave(self._substeps, dim=1)
        ctrl[:, nphys] = ctrl[:, nphys - 1]
        state0 = torch.from_numpy(self._state0[:n])
        state0[:, self._qpos_at] = self._qpos[at]
        state0[:, self._qvel_at] = self._qvel[at]
        state0[:, self._act_at] = self._act[at]
        self._run(self._state0[:n], self._ctrl[:n], self._states[:n], self._sensors[:n])

        states, sensors = torch.from_numpy(self._states[:n]), torch.from_numpy(self._sensors[:n])
        sanity = self.task.spec.sanity
        checked = states[:, self._checks]  # [n, n_c, nstate]
        ok = (checked[..., self._qpos_at].abs() <= sanity.max_abs_qpos).flatten(1).all(1)  # False for NaN too
        ok &= (checked[..., self._qvel_at].abs() <= sanity.max_abs_qvel).flatten(1).all(1)
        ok &= torch.isfinite(checked[..., self._act_at]).flatten(1).all(1)
        # MuJoCo's own reset of a diverging world stops its rollout: its time falls behind
        ok &= (states[:, -1, 0] - self._end_time).abs() < 0.5 * self.model.opt.timestep
        last = states[:, nphys - 1]
        qpos = torch.where(ok[:, None], last[:, self._qpos_at], self._qpos_start[at])
        qvel = torch.where(ok[:, None], last[:, self._qvel_at], self._qvel_start[at])
        act = torch.where(ok[:, None], last[:, self._act_at], self._act_start[at])
        self._qpos[at], self._qvel[at], self._act[at] = qpos, qvel, act
        valid = self._valid[at] & ok
        self._valid[at] = valid
        # site positions at the end state (an invalid world's, which is undefined, at the base step's start)
        sites = torch.where(ok[:, None], sensors[:, nphys, self._site_columns], sensors[:, 0, self._site_columns])
        sites = sites.reshape(n, self._nsites, 3)
        sensor = (sites[:, self._pairs[:, 0]] - sites[:, self._pairs[:, 1]]).norm(dim=-1)

        count = count + self._updates
        self._count[at] = count
        j = count // self._updates - 1  # the world's base step just simulated
        k = self._k[at]
        setpoint = start + ((j + 1) / k.double())[:, None] * (end - start)
        for key, value in (
            ("qpos", qpos),
            ("qvel", qvel),
            ("act", act),
            ("setpoint", setpoint),
            ("sensor", sensor),
            ("valid", valid),
        ):
            self._steps[key][worlds, j] = value
        ended = count == total
        done = worlds[ended]
        self._end_qpos[done], self._end_qvel[done], self._end_act[done] = qpos[ended], qvel[ended], act[ended]
        self._end_sensor[done] = sensor[ended]

    def _run(self, state0: np.ndarray, ctrl: np.ndarray, states: np.ndarray, sensors: np.ndarray) -> None:
        """One rollout call: initial states [n, nstate], controls [n, nstep, nu] (C-contiguous float64)
        -> states [n, nstep, nstate] and sensor values [n, nstep, nsensordata], written in place."""
        n, nstep = ctrl.shape[:2]
        if self._pool is None:  # first call in a forked child (_keep_inherited_pools)
            self._pool = mj_rollout.Rollout(nthread=self.nthread)
        with _without_mujoco_warnings():
            self._pool.rollout(
                [self.model] * n,
                self._datas,
                state0,
                ctrl,
                skip_checks=True,
                nstep=nstep,
                state=states,
                sensordata=sensors,
            )
