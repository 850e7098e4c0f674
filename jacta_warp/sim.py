"""BatchedSim: the MuJoCo Warp backend of ``Simulator`` (float32, CPU or CUDA; same kernels on both).

The interface, state layout and control law are those of ``jacta_warp.simulator``. The substep loop
of one base step is captured once as a warp graph (CUDA graph on the GPU) and replayed; worlds whose
action is shorter keep holding their final setpoint while the longer ones finish, and their end
state is recorded at their own ``k``. Validity is checked after every reference update; an invalid
world is put back to its start state at once (each world's physics is independent; the contact
pool is shared, and its overflow flags every world, since any of them may have lost contacts).
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager

import mujoco_warp as mjw
import torch
import warp as wp
from tensordict import TensorDict

from jacta_warp.simulator import Simulator, action_start, resolve_device, retarget
from jacta_warp.task import Task

_CAPACITY_OVERFLOW = int(mjw.OverflowType.ALL) & ~int(mjw.OverflowType.ITERATIONS | mjw.OverflowType.LS_ITERATIONS)
"""Overflow bits that mean lost contacts or constraints (solver iteration limits are not errors)."""


@wp.kernel
def _foh_reference(
    # In:
    control_count_in: wp.array[int],
    control_total_in: wp.array[int],
    setpoint_from_in: wp.array2d[float],
    setpoint_to_in: wp.array2d[float],
    actuator_in: wp.array[int],
    # Out:
    ctrl_out: wp.array2d[float],
):
    """ctrl = setpoint_from + min(t / (k n_c), 1) (setpoint_to - setpoint_from), t = the world's update count + 1."""
    world, i = wp.tid()
    alpha = wp.min(float(control_count_in[world] + 1) / float(control_total_in[world]), 1.0)
    start = setpoint_from_in[world, i]
    ctrl_out[world, actuator_in[i]] = start + alpha * (setpoint_to_in[world, i] - start)


@wp.kernel
def _check_worlds(
    # In:
    max_abs_qpos: float,
    max_abs_qvel: float,
    overflow_mask: int,
    qpos_start_in: wp.array2d[float],
    qvel_start_in: wp.array2d[float],
    act_start_in: wp.array2d[float],
    # In and out:
    qpos_io: wp.array2d[float],
    qvel_io: wp.array2d[float],
    act_io: wp.array2d[float],
    qacc_warmstart_io: wp.array2d[float],
    overflow_io: wp.array[int],
    valid_io: wp.array[int],
):
    """Flag worlds that are non-finite, out of bounds or overflowed; put them back to their start state."""
    world = wp.tid()
    ok = (overflow_io[world] & overflow_mask) == 0
    for i in range(qpos_io.shape[1]):
        x = qpos_io[world, i]
        if not wp.isfinite(x) or wp.abs(x) > max_abs_qpos:
            ok = False
    for i in range(qvel_io.shape[1]):
        x = qvel_io[world, i]
        if not wp.isfinite(x) or wp.abs(x) > max_abs_qvel:
            ok = False
    for i in range(act_io.shape[1]):
        if not wp.isfinite(act_io[world, i]):
            ok = False
    if not ok:
        valid_io[world] = 0
        overflow_io[world] = 0
        for i in range(qpos_io.shape[1]):
            qpos_io[world, i] = qpos_start_in[world, i]
        for i in range(qvel_io.shape[1]):
            qvel_io[world, i] = qvel_start_in[world, i]
            qacc_warmstart_io[world, i] = 0.0
        for i in range(act_io.shape[1]):
            act_io[world, i] = act_start_in[world, i]


@wp.kernel
def _increment(control_total_in: wp.array[int], control_count_io: wp.array[int]):
    """Count one control update in every world that is still inside its action."""
    world = wp.tid()
    if control_count_io[world] < control_total_in[world]:
        control_count_io[world] = control_count_io[world] + 1


@wp.kernel
def _record_base_step(
    # In:
    control_steps: int,
    control_count_in: wp.array[int],
    action_steps_in: wp.array[int],
    qpos_in: wp.array2d[float],
    qvel_in: wp.array2d[float],
    act_in: wp.array2d[float],
    site_xpos_in: wp.array2d[wp.vec3],
    sensor_sites_in: wp.array2d[int],
    setpoint_from_in: wp.array2d[float],
    setpoint_to_in: wp.array2d[float],
    valid_in: wp.array[int],
    # In and out:
    recorded_io: wp.array[int],
    # Out:
    end_qpos_out: wp.array2d[float],
    end_qvel_out: wp.array2d[float],
    end_act_out: wp.array2d[float],
    end_sensor_out: wp.array2d[float],
    steps_qpos_out: wp.array3d[float],
    steps_qvel_out: wp.array3d[float],
    steps_act_out: wp.array3d[float],
    steps_setpoint_out: wp.array3d[float],
    steps_sensor_out: wp.array3d[float],
    steps_valid_out: wp.array2d[int],
):
    """After a world's base step j: store its state, and its end state when j + 1 == k.

    A world whose action ended at an earlier base step holds its final setpoint and records nothing.
    """
    world = wp.tid()
    count = control_count_in[world]
    k = action_steps_in[world]
    if count % control_steps != 0 or count == 0 or recorded_io[world] >= count:
        return
    recorded_io[world] = count
    j = count / control_steps - 1
    alpha = float(j + 1) / float(k)
    for i in range(qpos_in.shape[1]):
        steps_qpos_out[world, j, i] = qpos_in[world, i]
    for i in range(qvel_in.shape[1]):
        steps_qvel_out[world, j, i] = qvel_in[world, i]
    for i in range(act_in.shape[1]):
        steps_act_out[world, j, i] = act_in[world, i]
    for i in range(setpoint_to_in.shape[1]):
        start = setpoint_from_in[world, i]
        steps_setpoint_out[world, j, i] = start + alpha * (setpoint_to_in[world, i] - start)
    for s in range(sensor_sites_in.shape[0]):
        gap = site_xpos_in[world, sensor_sites_in[s, 0]] - site_xpos_in[world, sensor_sites_in[s, 1]]
        steps_sensor_out[world, j, s] = wp.length(gap)
    steps_valid_out[world, j] = valid_in[world]
    if j + 1 == k:
        for i in range(qpos_in.shape[1]):
            end_qpos_out[world, i] = qpos_in[world, i]
        for i in range(qvel_in.shape[1]):
            end_qvel_out[world, i] = qvel_in[world, i]
        for i in range(act_in.shape[1]):
            end_act_out[world, i] = act_in[world, i]
        for s in range(sensor_sites_in.shape[0]):
            end_sensor_out[world, s] = steps_sensor_out[world, j, s]


VERBOSE_ENV = "JACTA_WARP_VERBOSE"
"""Environment switch: ``JACTA_WARP_VERBOSE=1`` keeps warp's banner and per-module load lines."""


def warp_quietly() -> None:
    """Silence warp's banner and per-module load messages unless ``JACTA_WARP_VERBOSE=1``. Runs when this module
    is imported (so every entry point, library use included, is quiet by default); the tools call it again
    in case something switched warp's output back on."""
    if os.environ.get(VERBOSE_ENV, "").strip().lower() in ("1", "true", "yes", "on"):
        wp.config.quiet = False
        return
    wp.config.quiet = True
    wp.config.log_level = wp.LOG_WARNING


warp_quietly()


class BatchedSim(Simulator):
    """``nworld`` MuJoCo Warp worlds of one task on one device (see ``Simulator``).

    Args:
        task: the task whose model is simulated.
        nworld: number of worlds.
        device: ``"cpu"``, ``"cuda"``, ``"cuda:N"``, or ``None``/``"auto"``.
        max_action_steps: largest ``k`` a rollout accepts (the planner's k_max).
        nconmax, njmax: per-world contact and constraint capacity; default from the task's
            ``capacity`` key, else MuJoCo Warp's heuristic.
        use_graph: replay a captured graph per base step (default on; off runs the same launches).
    """

    backend = "warp"

    def __init__(
        self,
        task: Task,
        nworld: int,
        device: str | torch.device | None = None,
        *,
        max_action_steps: int = 3,
        nconmax: int | None = None,
        njmax: int | None = None,
        use_graph: bool = True,
    ):
        super().__init__(task, nworld, resolve_device(device), max_action_steps)
        self.use_graph = use_graph
        capacity = task.spec.capacity
        if nconmax is None and capacity is not None:
            nconmax = capacity.nconmax
        if njmax is None and capacity is not None:
            njmax = capacity.njmax
        self._wp_device = wp.get_device(str(self.device))
        mjm = task.mj_model
        with wp.ScopedDevice(self._wp_device):
            self.model = mjw.put_model(mjm)
            self.model.opt.warn_overflow = 0  # overflow is reported per world through `valid`
            self.data = mjw.make_data(mjm, nworld=nworld, nconmax=nconmax, njmax=njmax)
            self.nconmax = self.data.naconmax // nworld
            self.njmax = self.data.njmax
            # a stream of its own: graphs cannot be captured on the legacy default stream
            self._stream = wp.Stream(self._wp_device) if self.device.type == "cuda" else None
        d = self.data
        nu, nq, nv, na = task.nu, task.nq, task.nv, mjm.na
        ns, kcap = task.n_sensors, max_action_steps

        def buffer(*shape: int, dtype: type = float) -> wp.array:
            return wp.zeros(shape, dtype=dtype, device=self._wp_device)

        self._control_count = buffer(nworld, dtype=int)
        self._recorded = buffer(nworld, dtype=int)
        self._control_total = buffer(nworld, dtype=int)
        self._action_steps = buffer(nworld, dtype=int)
        self._setpoint_from = buffer(nworld, nu)
        self._setpoint_to = buffer(nworld, nu)
        self._action = buffer(nworld, nu)
        self._qpos_start = buffer(nworld, nq)
        self._qvel_start = buffer(nworld, nv)
        self._act_start = buffer(nworld, na)
        self._valid = buffer(nworld, dtype=int)
        self._end_qpos = buffer(nworld, nq)
        self._end_qvel = buffer(nworld, nv)
        self._end_act = buffer(nworld, na)
        self._end_sensor = buffer(nworld, ns)
        self._steps_qpos = buffer(nworld, kcap, nq)
        self._steps_qvel = buffer(nworld, kcap, nv)
        self._steps_act = buffer(nworld, kcap, na)
        self._steps_setpoint = buffer(nworld, kcap, nu)
        self._steps_sensor = buffer(nworld, kcap, ns)
        self._steps_valid = buffer(nworld, kcap, dtype=int)
        self._actuators = wp.array(task.actuators.int().cpu().numpy(), dtype=int, device=self._wp_device)
        self._sensor_sites = wp.array(
            task.sensor_sites.int().cpu().numpy().reshape(ns, 2), dtype=int, device=self._wp_device
        )
        self._graph = None

        t = wp.to_torch
        self._qpos, self._qvel, self._act = t(d.qpos), t(d.qvel), t(d.act)
        self.setpoint = torch.zeros(nworld, nu, device=self.device)
        self._ctrl = t(d.ctrl)
        self._qacc_warmstart = t(d.qacc_warmstart)
        self._time = t(d.time)
        self._overflow = t(d.overflow)
        self._site_xpos = t(d.site_xpos)
        self.reset()

    # ------------------------------------------------------------------------- state access
    @property
    def qpos(self) -> torch.Tensor:
        """[nworld, nq] live view of the simulator's joint positions."""
        return self._qpos

    @property
    def qvel(self) -> torch.Tensor:
        """[nworld, nv] live view of the joint velocities."""
        return self._qvel

    @property
    def act(self) -> torch.Tensor:
        """[nworld, na] live view of the actuator activations."""
        return self._act

    def _write_state(self, state: TensorDict, index: torch.Tensor | slice) -> None:
        self._qpos[index] = state["qpos"]
        self._qvel[index] = state["qvel"]
        self._act[index] = state["act"]

    def _recorded_steps(self, k_max: int) -> TensorDict:
        t = wp.to_torch
        with self._on_sim_stream():
            return TensorDict(
                {
                    "qpos": t(self._steps_qpos)[:, :k_max].clone(),
                    "qvel": t(self._steps_qvel)[:, :k_max].clone(),
                    "act": t(self._steps_act)[:, :k_max].clone(),
                    "setpoint": t(self._steps_setpoint)[:, :k_max].clone(),
                    "sensor": t(self._steps_sensor)[:, :k_max].clone(),
                    "valid": t(self._steps_valid)[:, :k_max].bool(),
                },
                batch_size=[self.nworld, k_max],
                device=self.device,
            )

    # ------------------------------------------------------------------------- continuous batching
    def _begin(self, state: TensorDict, action: torch.Tensor, k: torch.Tensor, mask: torch.Tensor | None) -> None:
        with self._on_sim_stream():
            self._load(state, action, k, mask)

    def advance(self, base_steps: int = 1) -> None:
        """Run every world for ``base_steps`` base action steps (captured graph replays)."""
        with self._on_sim_stream():
            for _ in range(base_steps):
                if self.retargets:
                    self._retarget()
                self._base_step()

    def _retarget(self) -> None:
        """Re-aim the next base step of every valid world inside a multi-step action (``retarget``)."""
        t = wp.to_torch
        start, end, count, total = (
            t(a) for a in (self._setpoint_from, self._setpoint_to, self._control_count, self._control_total)
        )
        retarget(self.task, self.qpos, t(self._action), start, end, count, total, t(self._valid) != 0)

    def finished(self) -> torch.Tensor:
        """[nworld] bool: the world's action has ended (its end state is in ``end_state``)."""
        t = wp.to_torch
        return t(self._control_count) >= t(self._control_total)

    def end_state(self) -> TensorDict:
        """End states of the worlds' last finished actions (copies), as returned by ``rollout``."""
        t = wp.to_torch
        with self._on_sim_stream():
            out = TensorDict(
                {
                    "qpos": t(self._end_qpos).clone(),
                    "qvel": t(self._end_qvel).clone(),
                    "act": t(self._end_act).clone(),
                    "setpoint": t(self._setpoint_to).clone(),
                    "sensor": t(self._end_sensor).clone(),
                    "valid": t(self._valid).bool(),
                },
                batch_size=[self.nworld],
                device=self.device,
            )
            self.setpoint.copy_(out["setpoint"])
        return out

    def _penetration(self, qpos: torch.Tensor) -> torch.Tensor:
        """[nworld] deepest contact penetration (m, >= 0) of each world posed at ``qpos`` [nworld, nq].

        Overwrites the worlds' positions (velocities are untouched); call between actions only.
        """
        with self._on_sim_stream(), wp.ScopedDevice(self._wp_device):
            self.qpos.copy_(qpos)
            mjw.kinematics(self.model, self.data)
            mjw.collision(self.model, self.data)
            contact = self.data.contact
            dist = wp.to_torch(contact.dist)
            world = wp.to_torch(contact.worldid).long()
            used = torch.arange(dist.shape[0], device=self.device) < wp.to_torch(self.data.nacon)[0]
            depth = torch.where(used, (-dist).clamp_min(0.0), 0.0)
            out = torch.zeros(self.nworld, device=self.device)
            return out.scatter_reduce(0, world.clamp(0, self.nworld - 1), depth, reduce="amax")

    _SNAPSHOT = (
        "_control_count",
        "_control_total",
        "_action_steps",
        "_recorded",
        "_setpoint_from",
        "_setpoint_to",
        "_action",
        "_qpos_start",
        "_qvel_start",
        "_act_start",
        "_valid",
        "_end_qpos",
        "_end_qvel",
        "_end_act",
        "_end_sensor",
    )

    def snapshot(self) -> TensorDict:
        """Everything needed to resume the worlds mid-action exactly (copies), TensorDict [nworld]."""
        t = wp.to_torch
        with self._on_sim_stream():
            data = {name.lstrip("_"): t(getattr(self, name)).clone() for name in self._SNAPSHOT}
            data.update(
                qpos=self.qpos.clone(),
                qvel=self.qvel.clone(),
                act=self.act.clone(),
                qacc_warmstart=self._qacc_warmstart.clone(),
            )
        return TensorDict(data, batch_size=[self.nworld], device=self.device)

    def restore(self, snapshot: TensorDict) -> None:
        """Put the worlds back exactly as ``snapshot`` recorded them."""
        keys = (*(name.lstrip("_") for name in self._SNAPSHOT), "qpos", "qvel", "act", "qacc_warmstart")
        self._check_snapshot(snapshot, keys)
        t = wp.to_torch
        with self._on_sim_stream():
            for name in self._SNAPSHOT:
                t(getattr(self, name)).copy_(snapshot[name.lstrip("_")])
            self.qpos.copy_(snapshot["qpos"])
            self.qvel.copy_(snapshot["qvel"])
            self.act.copy_(snapshot["act"])
            self._qacc_warmstart.copy_(snapshot["qacc_warmstart"])

    def _load(self, state: TensorDict, action: torch.Tensor, k: torch.Tensor, mask: torch.Tensor | None) -> None:
        t = wp.to_torch

        def put(buffer: torch.Tensor, value: torch.Tensor) -> None:
            if mask is None:
                buffer.copy_(value)
            else:
                buffer.copy_(torch.where(mask.view(-1, *([1] * (buffer.dim() - 1))), value, buffer))

        begin = action_start(self.task, state, action, torch.float32)
        qpos, qvel, act = begin.qpos, begin.qvel, begin.act
        for buffer, value in (
            (self.qpos, qpos),
            (self.qvel, qvel),
            (self.act, act),
            (t(self._qpos_start), qpos),
            (t(self._qvel_start), qvel),
            (t(self._act_start), act),
        ):
            put(buffer, value)
        put(t(self._setpoint_from), begin.setpoint_from)
        put(t(self._setpoint_to), begin.setpoint_to)
        put(t(self._action), action.float())
        put(t(self._action_steps), k.int())
        put(t(self._control_total), k.int() * self.task.control_steps)
        zeros = torch.zeros(self.nworld, dtype=torch.int32, device=self.device)
        put(t(self._control_count), zeros)
        put(t(self._recorded), zeros)
        put(t(self._valid), begin.commanded.int())
        put(self._overflow, zeros)
        put(self._qacc_warmstart, torch.zeros_like(self._qacc_warmstart))
        self._time.zero_()

    def _base_step(self) -> None:
        with wp.ScopedDevice(self._wp_device):
            if not self.use_graph:
                self._base_step_launches()
                return
            if self._graph is None:
                # The first base step runs eagerly (compiling every kernel), then is captured for replay.
                self._base_step_launches()
                with wp.ScopedCapture(stream=self._stream) as capture:
                    self._base_step_launches()
                self._graph = capture.graph
                return
            wp.capture_launch(self._graph, stream=self._stream)

    def _base_step_launches(self) -> None:
        task, m, d, n = self.task, self.model, self.data, self.nworld
        sanity = task.spec.sanity
        for _ in range(task.control_steps):
            wp.launch(
                _foh_reference,
                dim=(n, task.nu),
                inputs=[
                    self._control_count,
                    self._control_total,
                    self._setpoint_from,
                    self._setpoint_to,
                    self._actuators,
                ],
                outputs=[d.ctrl],
            )
            for _ in range(task.control_substeps):
                mjw.step(m, d)
            wp.launch(
                _check_worlds,
                dim=n,
                inputs=[
                    sanity.max_abs_qpos,
                    sanity.max_abs_qvel,
                    _CAPACITY_OVERFLOW,
                    self._qpos_start,
                    self._qvel_start,
                    self._act_start,
                ],
                outputs=[d.qpos, d.qvel, d.act, d.qacc_warmstart, d.overflow, self._valid],
            )
            wp.launch(_increment, dim=n, inputs=[self._control_total], outputs=[self._control_count])
        mjw.kinematics(m, d)
        wp.launch(
            _record_base_step,
            dim=n,
            inputs=[
                task.control_steps,
                self._control_count,
                self._action_steps,
                d.qpos,
                d.qvel,
                d.act,
                d.site_xpos,
                self._sensor_sites,
                self._setpoint_from,
                self._setpoint_to,
                self._valid,
                self._recorded,
            ],
            outputs=[
                self._end_qpos,
                self._end_qvel,
                self._end_act,
                self._end_sensor,
                self._steps_qpos,
                self._steps_qvel,
                self._steps_act,
                self._steps_setpoint,
                self._steps_sensor,
                self._steps_valid,
            ],
        )

    @contextmanager
    def _on_sim_stream(self) -> Iterator[None]:
        """Run torch and warp work on the simulator's own stream, ordered after the caller's."""
        if self._stream is None:
            yield
            return
        caller = torch.cuda.current_stream(self.device)
        mine = wp.stream_to_torch(self._stream)
        mine.wait_stream(caller)
        with torch.cuda.stream(mine), wp.ScopedStream(self._stream):
            yield
        caller.wait_stream(mine)
