"""Stream a trained jacta-train policy to Spot (bosdyn-client 5.x), or dry-run it on a MuJoCo twin.

    python tools/deploy_spot.py --checkpoint RUN_DIR                       # dry run on the twin
    python tools/deploy_spot.py --checkpoint RUN_DIR --hostname HOST --execute
    python tools/deploy_spot.py --checkpoint RUN_DIR --hostname spot1=H1 --hostname spot2=H2 --execute

One loop serves both: every ``1 / rate_hz`` s it reads the joint states, at every action boundary
(``action_time_step``, 0.4 s) evaluates π(s, s_g) on the measured state and starts the simulator's
first-order hold from the last setpoint to ``clamp(q_measured + a α_max, ctrl range)``, and sends
the hold's reference at this tick: ``setpoint + min(c / n, 1) (target - setpoint)`` for the c-th
tick (c = 1..n) of the n = rate_hz · action_time_step ticks of the action, exactly the sampling
of ``jacta_warp.sim``'s ``_foh_reference``. Velocity commands are zero, the gains are the MJCF
position actuators' (kp, kv) and the feed-forward load is the model's gravity compensation
(``gravcomp`` bodies) at the setpoint, so the robot's servo law k_q_p (q* - q) + k_qd_p (0 - q̇) +
load is the twin's actuator law.

Robot path (``--execute``): authenticate (BOSDYN_CLIENT_USERNAME / BOSDYN_CLIENT_PASSWORD, else a
prompt), time sync, refuse when E-stopped or no E-stop endpoint is registered, take the body lease
(kept alive, returned at exit), power on, stand or sit, start the robot state stream, activate
joint control and stream ``JointControlStreamRequest``s (positions, zero velocity, load, gains,
``velocity_safety_limit`` and an ``end_time`` ``command_horizon_s`` ahead, so a stalled stream
stops the robot). ``--mode arm-trajectory`` drives arm-only tasks with one ``ArmJointMoveCommand``
per action instead (no joint-control licence needed).

Safety: commands clamped to the model's joint ranges (less a margin), policy targets to the ctrl
ranges as in simulation; each message's position change limited to ``max_joint_speed / rate_hz``;
gains ramped in over ``gain_ramp_s`` while the feed-forward load blends from the load measured at
activation to the model's; the joints then move to the task's start pose at ``move_speed``. A
watchdog, checked every tick, stops the stream and brings the robot to a safe state (sit, safe
power off, lease returned) on stale or non-finite joint or object state, a non-finite action, a
loop more than ``command_horizon_s`` behind (the robot has stopped itself by then), an E-stop, a
closed stream or Ctrl-C. The tool refuses to start when the checkpoint's metadata disagrees with
the task files or its joints are not the robot's.

Joints are matched by name: the checkpoint's ``robot_joints`` are Spot's SDK joint names
(``fl.hx`` .. ``hr.kn``, ``arm0.sh0`` .. ``arm0.f1x``), prefixed ``<robot>/`` in multi-robot tasks;
each ``--hostname PREFIX=HOST[:PORT]`` serves the joints of that prefix. Joints of the robot that the
policy does not drive are held at their activation pose with the SDK example's gains and their
activation load as feed-forward.
"""

from __future__ import annotations

import argparse
import dataclasses
import getpass
import json
import math
import os
import queue
import signal
import socket
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, Protocol

import mujoco
import numpy as np
import torch

from jacta_rl.policy import Policy, load_policy
from jacta_warp.files import write_json
from jacta_warp.planner.rewards import weighted_distance
from jacta_warp.state import quat_conjugate, quat_multiply, quat_to_rotvec
from jacta_warp.task import Task, load_task

SPOT_JOINTS = (
    *(f"{leg}.{j}" for leg in ("fl", "fr", "hl", "hr") for j in ("hx", "hy", "kn")),
    *(f"arm0.{j}" for j in ("sh0", "sh1", "el0", "el1", "wr0", "wr1", "f1x")),
)
"""Spot's joints in the SDK's streaming order (``bosdyn.api.spot.spot_constants_pb2.JOINT_INDEX_*``)."""
ARM_JOINTS = SPOT_JOINTS[12:18]
"""The six joints of ``ArmJointPosition`` (sh0 .. wr1); the gripper arm0.f1x is a separate command."""

ARM_POINTS = 10
"""Most knots per ArmJointMoveCommand: segments are straight lines in joint space (a hold's ramp,
the move to the start pose), so knots at the ends and evenly between lose nothing."""

HOLD_GAINS = {
    "hx": (624.0, 5.2),
    "hy": (936.0, 5.2),
    "kn": (286.0, 2.04),
    "sh0": (1020.0, 10.2),
    "sh1": (255.0, 15.3),
    "el0": (204.0, 10.2),
    "el1": (102.0, 2.04),
    "wr0": (102.0, 2.04),
    "wr1": (102.0, 2.04),
    "f1x": (16.0, 0.32),
}
"""(k_q_p N·m/rad, k_qd_p N·m·s/rad) per joint kind for joints the policy does not drive: the Spot
SDK joint-control example's position-control gains."""


class DeployError(RuntimeError):
    """The tool refuses to start (mismatched checkpoint, task or robot) or the robot refused a step."""


# ----------------------------------------------------------------------------- configuration
@dataclass(frozen=True, kw_only=True)
class Safety:
    max_joint_speed: float = 1.0
    """Largest commanded position change per second, rad/s (each message moves at most this / rate)."""
    velocity_limit: float = 3.0
    """``velocity_safety_limit`` sent in every update, rad/s: beyond it the robot faults itself."""
    gain_ramp_s: float = 1.0
    """Gains rise linearly from 0 to full over this time after activation, s."""
    command_horizon_s: float = 0.1
    """``end_time`` of each message is this far ahead, s: a stream that stalls longer stops the robot."""
    state_timeout_s: float = 0.1
    """Joint state older than this stops the run, s."""
    object_timeout_s: float = 0.3
    """Object pose older than this stops the run, s."""
    limit_margin: float = 0.02
    """Commands stay this far inside the model's joint ranges, rad."""
    move_speed: float = 0.3
    """Speed of the move from the activation pose to the task's start pose, rad/s."""
    estop_poll_s: float = 0.05
    """Period of the E-stop status check on the robot, s."""


@dataclass(frozen=True)
class Robot:
    """One Spot: the prefix of its joints in the task (``""`` for single-robot tasks) and its address."""

    prefix: str
    hostname: str
    port: int | None = None
    """gRPC port (None: ``--port``)."""


def parse_hostname(value: str) -> Robot:
    """``[PREFIX=]HOST[:PORT]``, PREFIX without its trailing slash (e.g. ``spot1=192.168.80.3``)."""
    prefix, _, address = value.rpartition("=")
    host, colon, port = address.rpartition(":")
    if not colon:
        host, port = address, ""
    return Robot(f"{prefix}/" if prefix else "", host, int(port) if port else None)


# ----------------------------------------------------------------------------- task and joints
@dataclass(frozen=True)
class Deployment:
    """The policy, its task, and where each of its joints lives on the robots."""

    policy: Policy
    task: Task
    robots: tuple[str, ...]
    """Robot prefixes, in the order of ``--hostname``."""
    robot_of: np.ndarray
    """[nu] index into ``robots`` of each policy joint."""
    sdk_index: np.ndarray
    """[nu] SDK joint index (into ``SPOT_JOINTS``) of each policy joint."""
    kp: np.ndarray
    """[nu] MJCF actuator position gains, N·m/rad."""
    kv: np.ndarray
    """[nu] MJCF actuator damping gains, N·m·s/rad."""
    lower: np.ndarray
    """[nu] lowest command at any time: the model's joint range less the margin (else the ctrl range), rad.
    Policy targets also stay in the ctrl range, as in the simulator."""
    upper: np.ndarray
    """[nu] highest command, rad."""

    scratch: mujoco.MjData = field(repr=False)
    """Model data for ``gravity_load`` (loop thread only)."""

    @property
    def nu(self) -> int:
        return int(self.sdk_index.size)

    def gravity_load(self, q: np.ndarray) -> np.ndarray:
        """[nu] the model's gravity compensation torque of the policy joints at q [nu], N·m: what the
        twin's ``gravcomp`` bodies get for free, sent to the robot as feed-forward (zero without gravcomp)."""
        task, d = self.task, self.scratch
        d.qpos[:] = task.start_qpos.double().numpy()
        d.qpos[task.robot_qpos.numpy()] = q
        d.qvel[:] = 0.0
        mujoco.mj_forward(task.mj_model, d)
        return d.qfrc_gravcomp[task.robot_dofs.numpy()].copy()

    def joints_of(self, robot: int) -> np.ndarray:
        """Policy joint indices that robot ``robot`` carries."""
        return np.flatnonzero(self.robot_of == robot)


def split_joint(name: str) -> tuple[str, str]:
    """``"spot1/arm0.sh0"`` -> ``("spot1/", "arm0.sh0")``; ``"arm0.sh0"`` -> ``("", "arm0.sh0")``."""
    prefix, _, joint = name.rpartition("/")
    return (f"{prefix}/" if prefix else ""), joint


def prepare(policy: Policy, robots: list[str] | None, safety: Safety) -> Deployment:
    """Load the checkpoint's task and check it against the checkpoint; map the joints onto the robots.

    ``robots``: the robot prefixes to serve (None: every prefix of the checkpoint's joints).
    Raises ``DeployError`` naming the mismatch.
    """
    meta = policy.metadata
    try:
        task = load_task(meta["task"])
    except ValueError as err:
        raise DeployError(f"checkpoint {policy.path} was trained on task {meta['task']!r}: {err}") from err
    m = task.mj_model
    expected = {
        "robot_joints": list(task.spec.robot_joints),
        "object_joints": list(task.spec.object_joints),
        "actuators": [m.actuator(int(a)).name for a in task.actuators],
        "nq": task.nq,
        "nv": task.nv,
        "action_time_step": task.action_time_step,
    }
    for key, value in expected.items():
        if meta[key] != value:
            raise DeployError(
                f"checkpoint {policy.path}: {key} {meta[key]!r} differs from task {task.name!r}: {value!r}"
            )
    for key in ("action_magnitude", "ctrl_lower", "ctrl_upper"):
        value = getattr(task, key)
        if not np.allclose(meta[key], value.numpy(), atol=1e-6):
            raise DeployError(f"checkpoint {policy.path}: {key} {meta[key]} differs from task {task.name!r}")
    prefixes, sdk = [], []
    for name in meta["robot_joints"]:
        prefix, joint = split_joint(name)
        if joint not in SPOT_JOINTS:
            raise DeployError(f"checkpoint joint {name!r} is not a Spot joint (expected [prefix/]one of {SPOT_JOINTS})")
        prefixes.append(prefix)
        sdk.append(SPOT_JOINTS.index(joint))
    known = list(dict.fromkeys(prefixes))
    robots = known if robots is None else robots
    if sorted(robots) != sorted(known):
        raise DeployError(
            f"task {task.name!r} drives robots {known} (by joint prefix) but --hostname names {robots}; "
            "give one --hostname [PREFIX=]HOST per robot"
        )
    acts = task.actuators.numpy()
    kp = m.actuator_gainprm[acts, 0].astype(np.float64)
    kv = -m.actuator_biasprm[acts, 2].astype(np.float64)
    if (kp <= 0).any() or (kv < 0).any():
        raise DeployError(f"task {task.name!r}: every robot actuator must be a position actuator with kp > 0, kv >= 0")
    joint_ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in meta["robot_joints"]]
    jlow = np.where(m.jnt_limited[joint_ids], m.jnt_range[joint_ids, 0] + safety.limit_margin, -np.inf)
    jhigh = np.where(m.jnt_limited[joint_ids], m.jnt_range[joint_ids, 1] - safety.limit_margin, np.inf)
    lower = np.where(np.isfinite(jlow), jlow, task.ctrl_lower.double().numpy())
    upper = np.where(np.isfinite(jhigh), jhigh, task.ctrl_upper.double().numpy())
    if (lower > upper).any():
        raise DeployError(f"task {task.name!r}: a joint range is narrower than twice the margin {safety.limit_margin}")
    return Deployment(
        policy,
        task,
        tuple(robots),
        np.array([robots.index(p) for p in prefixes]),
        np.array(sdk),
        kp,
        kv,
        lower,
        upper,
        mujoco.MjData(m),
    )


# ----------------------------------------------------------------------------- the command schedule
@dataclass
class Setpoint:
    """What the loop commands for the policy joints at one tick."""

    positions: np.ndarray
    """[nu] joint position references, rad."""
    gain_scale: float
    """Fraction of the full gains (ramps 0 -> 1 after activation)."""
    load: np.ndarray
    """[nu] feed-forward torque at full gains: the model's gravity compensation at the setpoint, N·m."""
    phase: Literal["ramp", "move", "policy", "hold"]


class Schedule:
    """Ticks of one run: gain ramp at the activation pose, move to the task's start pose, the policy's
    actions (first-order hold, clamped and rate-limited), then a short hold of the last setpoint."""

    def __init__(self, dep: Deployment, rate_hz: float, safety: Safety, n_actions: int):
        n = rate_hz * dep.task.action_time_step
        if abs(n - round(n)) > 1e-6 or round(n) < 1:
            raise DeployError(
                f"rate {rate_hz} Hz is not a whole number of ticks per {dep.task.action_time_step} s action"
            )
        self.dep, self.rate, self.safety = dep, rate_hz, safety
        self.ticks_per_action = round(n)
        self.n_actions = n_actions
        self.n_ramp = max(1, math.ceil(safety.gain_ramp_s * rate_hz))
        self.n_hold = self.ticks_per_action
        self.max_step = safety.max_joint_speed / rate_hz
        self.start = dep.task.start_qpos.double().numpy()[dep.task.robot_qpos.numpy()]
        self.clamped = 0
        """Messages whose position the limits changed."""

    def begin(self, activation: np.ndarray) -> None:
        """Plan the ramp and the move from the measured activation pose [nu] to the task's start pose."""
        self.activation = activation.copy()
        self.last = activation.copy()
        self.n_move = max(1, math.ceil(np.abs(self.start - activation).max() / self.safety.move_speed * self.rate))
        self.policy_start = self.n_ramp + self.n_move
        self.total = self.policy_start + self.n_actions * self.ticks_per_action + self.n_hold
        self.hold_from = self.target = self.start.copy()

    def is_action_start(self, tick: int) -> bool:
        """The loop evaluates the policy at this tick (its first message starts a new hold)."""
        k = tick - self.policy_start
        return 0 <= k < self.n_actions * self.ticks_per_action and k % self.ticks_per_action == 0

    def start_action(self, q_measured: np.ndarray, action: np.ndarray) -> None:
        """Hold from the last hold's target to clamp(q_measured + a α_max, ctrl range) (sim.py's _load)."""
        dep = self.dep
        alpha = dep.task.action_magnitude.double().numpy()
        ctrl_low, ctrl_high = dep.task.ctrl_lower.double().numpy(), dep.task.ctrl_upper.double().numpy()
        self.hold_from = self.target
        self.target = np.clip(q_measured + np.clip(action, -1.0, 1.0) * alpha, ctrl_low, ctrl_high)

    def setpoint(self, tick: int, with_load: bool = True) -> Setpoint:
        """The reference of this tick, after the joint-range clamp and the per-message step limit
        (``with_load`` False: skip the gravity load, leaving zeros)."""
        if tick < self.n_ramp:
            raw, scale, phase = self.activation, (tick + 1) / self.n_ramp, "ramp"
        elif tick < self.policy_start:
            c = (tick - self.n_ramp + 1) / self.n_move
            raw, scale, phase = self.activation + c * (self.start - self.activation), 1.0, "move"
        elif tick < self.total - self.n_hold:
            c = (tick - self.policy_start) % self.ticks_per_action + 1
            raw = self.hold_from + min(c / self.ticks_per_action, 1.0) * (self.target - self.hold_from)
            scale, phase = 1.0, "policy"
        else:
            raw, scale, phase = self.target, 1.0, "hold"
        safe = np.clip(raw, self.dep.lower, self.dep.upper)
        safe = self.last + np.clip(safe - self.last, -self.max_step, self.max_step)
        self.clamped += int(not np.allclose(safe, raw, rtol=0.0, atol=1e-9))
        self.last = safe
        load = self.dep.gravity_load(safe) if with_load else np.zeros(self.dep.nu)
        return Setpoint(safe, scale, load, phase)

    def preview(self, tick: int, count: int) -> np.ndarray:
        """Setpoint positions [count, nu] of ticks tick .. tick + count - 1, leaving the schedule as it was."""
        saved = self.last.copy(), self.clamped
        out = np.stack([self.setpoint(t, with_load=False).positions for t in range(tick, tick + count)])
        self.last, self.clamped = saved
        return out


# ----------------------------------------------------------------------------- state sources
@dataclass
class JointState:
    """Measured joints of one robot in SDK order, and when they arrived (local perf_counter s)."""

    position: np.ndarray
    velocity: np.ndarray
    load: np.ndarray
    received: float


@dataclass
class ObjectState:
    """qpos and qvel of every object joint of the task, by joint name, and the oldest receipt time."""

    qpos: dict[str, np.ndarray]
    qvel: dict[str, np.ndarray]
    received: float


class Link(Protocol):
    """One robot (or its twin) as the loop sees it."""

    def state(self) -> JointState: ...

    def send(self, setpoint: Setpoint, joints: np.ndarray, tick: int) -> None: ...

    def failure(self) -> str | None: ...


class Twin:
    """The task's MuJoCo model driven by the loop's setpoints: the dry run's robot, or the object source
    ``sim``. Each tick holds the setpoint as the actuators' ctrl for ``1 / rate_hz`` s of physics."""

    def __init__(self, dep: Deployment, rate_hz: float):
        task = dep.task
        substeps = 1.0 / (rate_hz * task.timestep)
        if abs(substeps - round(substeps)) > 1e-6 or round(substeps) < 1:
            raise DeployError(f"the twin needs 1 / rate_hz to be a multiple of the physics step {task.timestep} s")
        self.dep, self.substeps = dep, round(substeps)
        self.model = task.mj_model
        self.data = mujoco.MjData(self.model)
        self.data.qpos[:] = task.start_qpos.double().numpy()
        self.data.qvel[:] = task.start_qvel.double().numpy()
        self.data.ctrl[task.actuators.numpy()] = self.data.qpos[task.robot_qpos.numpy()]
        mujoco.mj_forward(self.model, self.data)
        self._robot_q, self._robot_v = task.robot_qpos.numpy(), task.robot_dofs.numpy()
        self._joint_ids = {
            n: mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in task.spec.object_joints
        }
        self.lock = threading.Lock()

    def step(self, positions: np.ndarray) -> None:
        """Advance 1 / rate_hz s with ctrl = positions [nu] on the policy's actuators."""
        with self.lock:
            self.data.ctrl[self.dep.task.actuators.numpy()] = positions
            mujoco.mj_step(self.model, self.data, nstep=self.substeps)

    def policy_joint_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q [nu], q̇ [nu]) of the policy joints."""
        with self.lock:
            return self.data.qpos[self._robot_q].copy(), self.data.qvel[self._robot_v].copy()

    def objects(self) -> ObjectState:
        with self.lock:
            qpos, qvel = {}, {}
            for name, j in self._joint_ids.items():
                qa, da = self.model.jnt_qposadr[j], self.model.jnt_dofadr[j]
                nq, nv = self.dep.task.layout.qpos_of(j).size, self.dep.task.layout.dofs_of(j).size
                qpos[name] = self.data.qpos[qa : qa + nq].copy()
                qvel[name] = self.data.qvel[da : da + nv].copy()
            return ObjectState(qpos, qvel, time.perf_counter())


class TwinLink:
    """One robot of the dry run: its joints live in the twin (which the loop steps); the record is the
    stream this robot would be sent (policy joints only)."""

    def __init__(self, twin: Twin, dep: Deployment, safety: Safety, index: int):
        self.twin, self.dep, self.safety = twin, dep, safety
        self.joints = dep.joints_of(index)
        self.record: list[dict] = []

    def state(self) -> JointState:
        q, v = self.twin.policy_joint_state()
        position = np.full(len(SPOT_JOINTS), np.nan)
        velocity = np.full(len(SPOT_JOINTS), np.nan)
        sdk = self.dep.sdk_index[self.joints]
        position[sdk], velocity[sdk] = q[self.joints], v[self.joints]
        return JointState(position, velocity, np.zeros(len(SPOT_JOINTS)), time.perf_counter())

    def send(self, setpoint: Setpoint, joints: np.ndarray, tick: int) -> None:
        s = setpoint.gain_scale
        self.record.append(
            {
                "tick": tick,
                "phase": setpoint.phase,
                "position": setpoint.positions[joints].tolist(),
                "load_at_full_gain": setpoint.load[joints].tolist(),
                "k_q_p": (s * self.dep.kp[joints]).tolist(),
                "k_qd_p": (s * self.dep.kv[joints]).tolist(),
                "end_time_ahead_s": self.safety.command_horizon_s,
                "velocity_safety_limit": self.safety.velocity_limit,
            }
        )

    def failure(self) -> str | None:
        return None


def tangent_difference(joint_type: int, q: np.ndarray, q0: np.ndarray) -> np.ndarray:
    """q ⊖ q0 of one joint (free: position, then body-frame rotation vector; ball: rotation vector)."""
    if joint_type not in (int(mujoco.mjtJoint.mjJNT_FREE), int(mujoco.mjtJoint.mjJNT_BALL)):
        return q - q0
    split = 3 if joint_type == int(mujoco.mjtJoint.mjJNT_FREE) else 0
    quat, quat0 = torch.from_numpy(q[split:]), torch.from_numpy(q0[split:])
    rotation = quat_to_rotvec(quat_multiply(quat_conjugate(quat0), quat)).numpy()
    return np.concatenate((q[:split] - q0[:split], rotation))


class UdpObjects:
    """Object poses from a motion-capture bridge: UDP datagrams of JSON
    ``{"qpos": {"<object joint>": [...]}, "qvel": {"<object joint>": [...]}}`` (qvel optional: then
    the tangent-space difference of the last two poses over their arrival times)."""

    def __init__(self, dep: Deployment, address: str):
        host, _, port = address.removeprefix("udp://").rpartition(":")
        self.dep = dep
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((host or "0.0.0.0", int(port)))
        self.sock.settimeout(0.05)
        self.address = self.sock.getsockname()
        self._latest: dict[str, tuple[np.ndarray, np.ndarray | None, float]] = {}
        self._previous: dict[str, tuple[np.ndarray, float]] = {}
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._errors: list[str] = []
        layout, m = dep.task.layout, dep.task.mj_model
        self._widths = {}
        for name in dep.task.spec.object_joints:
            j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
            self._widths[name] = (layout.qpos_of(j).size, layout.dofs_of(j).size, int(m.jnt_type[j]))
        self._thread = threading.Thread(target=self._receive, daemon=True)
        self._thread.start()

    def _receive(self) -> None:
        while not self._stop.is_set():
            try:
                packet, _ = self.sock.recvfrom(65536)
            except (TimeoutError, OSError):
                continue
            now = time.perf_counter()
            try:
                message = json.loads(packet)
                for name, q in message["qpos"].items():
                    if name not in self._widths:
                        continue
                    nq, nv, _ = self._widths[name]
                    q = np.asarray(q, dtype=np.float64).reshape(nq)
                    v = message.get("qvel", {}).get(name)
                    v = None if v is None else np.asarray(v, dtype=np.float64).reshape(nv)
                    with self._lock:
                        if name in self._latest:
                            self._previous[name] = self._latest[name][0], self._latest[name][2]
                        self._latest[name] = (q, v, now)
            except (ValueError, KeyError, TypeError, AttributeError) as err:
                with self._lock:
                    self._errors.append(f"bad object packet: {err}")

    def _velocity(self, name: str, q: np.ndarray, t: float) -> np.ndarray:
        _, nv, jtype = self._widths[name]
        if name not in self._previous or self._previous[name][1] >= t:
            return np.zeros(nv)
        q0, t0 = self._previous[name]
        return tangent_difference(jtype, q, q0) / (t - t0)

    def objects(self) -> ObjectState:
        with self._lock:
            if self._errors:
                raise DeployError(self._errors[-1])
            missing = [n for n in self._widths if n not in self._latest]
            if missing:
                return ObjectState({}, {}, -math.inf)
            qpos, qvel, oldest = {}, {}, math.inf
            for name, (q, v, t) in self._latest.items():
                qpos[name] = q
                qvel[name] = v if v is not None else self._velocity(name, q, t)
                oldest = min(oldest, t)
            return ObjectState(qpos, qvel, oldest)

    def close(self) -> None:
        self._stop.set()
        self._thread.join()
        self.sock.close()


# ----------------------------------------------------------------------------- the robot
@dataclass(frozen=True, kw_only=True)
class Connection:
    """How to reach the robots: port and certificate of their gRPC endpoints, and the credentials."""

    port: int = 443
    cert: Path | None = None
    """PEM file of the CA that signed the robots' certificates (None: the one bosdyn-client ships)."""
    username: str = ""
    password: str = field(default="", repr=False)
    timeout_s: float = 5.0
    """Timeout of each unary RPC, s."""


def credentials() -> tuple[str, str]:
    """BOSDYN_CLIENT_USERNAME / BOSDYN_CLIENT_PASSWORD from the environment, else asked for."""
    username = os.environ.get("BOSDYN_CLIENT_USERNAME") or input("Spot username: ")
    password = os.environ.get("BOSDYN_CLIENT_PASSWORD") or getpass.getpass("Spot password: ")
    return username, password


class SpotLink:
    """One Spot through bosdyn-client: checks, lease, power, posture, then joint streaming or arm
    trajectories; ``close`` always ends the stream, brings the robot to a safe state and returns the lease.

    Args:
        robot: prefix and hostname.
        dep: the deployment (its joints of ``robot`` are this link's).
        index: the robot's index in ``dep.robots``.
        schedule: the loop's schedule (``arm-trajectory`` previews whole segments of it).
        mode: ``joint-stream`` (joint-control licence) or ``arm-trajectory`` (ArmJointMoveCommand per segment).
        posture: ``stand`` or ``sit`` before control starts.
    """

    def __init__(
        self,
        robot: Robot,
        dep: Deployment,
        index: int,
        schedule: Schedule,
        safety: Safety,
        connection: Connection,
        mode: Literal["joint-stream", "arm-trajectory"],
        posture: Literal["stand", "sit"],
    ):
        self.spec, self.dep, self.index, self.schedule = robot, dep, index, schedule
        self.safety, self.connection, self.mode, self.posture = safety, connection, mode, posture
        self.joints = dep.joints_of(index)
        self.events: list[str] = []
        """What the link did, in order (connect, lease, power, ..., lease returned)."""
        self._failure: str | None = None
        self._closing = threading.Event()
        self._latest: JointState | None = None
        self._state_lock = threading.Lock()
        self._queue: queue.Queue = queue.Queue()
        self._threads: list[threading.Thread] = []
        self._keepalive = None
        self._stream_thread: threading.Thread | None = None
        self._state_call = None
        self._sent = 0
        self.stream_closed_at: float | None = None
        """time.time() when this link ended its command stream."""

    # ------------------------------------------------------------------------- setup
    def connect(self) -> None:
        """Authenticate, time sync, E-stop checks and the joint check; takes nothing over yet."""
        import bosdyn.client
        from bosdyn.api import estop_pb2
        from bosdyn.client.estop import EstopClient
        from bosdyn.client.robot_command import RobotCommandClient, RobotCommandStreamingClient
        from bosdyn.client.robot_state import RobotStateClient, RobotStateStreamingClient

        c = self.connection
        sdk = bosdyn.client.create_standard_sdk("jacta-deploy-spot")
        if c.cert is not None:
            sdk.load_robot_cert(str(c.cert))
        sdk.register_service_client(RobotCommandStreamingClient)
        sdk.register_service_client(RobotStateStreamingClient)
        self.robot = sdk.create_robot(self.spec.hostname)
        self.robot.update_secure_channel_port(self.spec.port or c.port)
        self.robot.authenticate(c.username, c.password, timeout=c.timeout_s)
        self.robot.time_sync.wait_for_sync(timeout_sec=c.timeout_s)
        self._log(f"connected to {self.robot.get_id().serial_number}, time synced")
        self.estop_client = self.robot.ensure_client(EstopClient.default_service_name)
        status = self.estop_client.get_status(timeout=c.timeout_s)
        if status.stop_level != estop_pb2.ESTOP_LEVEL_NONE:
            raise DeployError(f"{self.spec.hostname} is E-stopped; release the E-stop first")
        if not status.endpoints:
            raise DeployError(f"{self.spec.hostname} has no E-stop endpoint: start an E-stop client first")
        self.state_client = self.robot.ensure_client(RobotStateClient.default_service_name)
        self.command_client = self.robot.ensure_client(RobotCommandClient.default_service_name)
        names = [j.name for j in self.state_client.get_robot_state(timeout=c.timeout_s).kinematic_state.joint_states]
        self.n_joints = len(names)
        if tuple(names) != SPOT_JOINTS[: len(names)] or len(names) not in (12, 19):
            raise DeployError(f"{self.spec.hostname} reports joints {names}, not Spot's {SPOT_JOINTS[:12]} (+ arm)")
        missing = [SPOT_JOINTS[i] for i in self.dep.sdk_index[self.joints] if i >= self.n_joints]
        if missing:
            raise DeployError(f"checkpoint drives {missing}, which {self.spec.hostname} does not have")
        if self.mode == "arm-trajectory" and not set(self.dep.sdk_index[self.joints]) <= set(range(12, 19)):
            raise DeployError("--mode arm-trajectory needs a task that drives only arm joints")
        self._log(f"joints match ({self.n_joints} joints)")

    def take_over(self) -> None:
        """Lease (kept alive), power on, posture, state feed, E-stop watch; joint mode starts its stream."""
        from bosdyn.client.lease import LeaseClient, LeaseKeepAlive
        from bosdyn.client.robot_command import blocking_sit, blocking_stand

        lease_client = self.robot.ensure_client(LeaseClient.default_service_name)
        self._keepalive = LeaseKeepAlive(lease_client, must_acquire=True, return_at_exit=True)
        self._log("lease acquired")
        self.robot.power_on(timeout_sec=20)
        self._log("powered on")
        (blocking_stand if self.posture == "stand" else blocking_sit)(self.command_client, timeout_sec=10)
        self._log(f"posture {self.posture}")
        self._start_thread(self._watch_estop)
        self._start_thread(self._stream_state if self.mode == "joint-stream" else self._poll_state)
        deadline = time.perf_counter() + self.connection.timeout_s
        while self._latest is None and self._failure is None:
            if time.perf_counter() > deadline:
                raise DeployError(f"{self.spec.hostname}: no joint state within {self.connection.timeout_s} s")
            time.sleep(0.005)

    def _start_thread(self, target) -> None:
        thread = threading.Thread(target=target, daemon=True)
        thread.start()
        self._threads.append(thread)

    def _log(self, event: str) -> None:
        self.events.append(event)
        print(f"[{self.spec.prefix or 'spot'}] {event}", flush=True)

    def _fail(self, reason: str) -> None:
        if self._failure is None and not self._closing.is_set():
            self._failure = reason

    # ------------------------------------------------------------------------- background feeds
    def _stream_state(self) -> None:
        from bosdyn.client.robot_state import RobotStateStreamingClient

        client = self.robot.ensure_client(RobotStateStreamingClient.default_service_name)
        try:
            self._state_call = client.get_robot_state_stream()
            for message in self._state_call:
                js = message.joint_states
                state = JointState(np.array(js.position), np.array(js.velocity), np.array(js.load), time.perf_counter())
                if state.position.size != self.n_joints or not np.isfinite(state.position).all():
                    self._fail(f"robot state stream sent {state.position.size} joints or non-finite values")
                with self._state_lock:
                    self._latest = state
                if self._closing.is_set():
                    return
            self._fail("robot state stream ended")
        except Exception as err:
            self._fail(f"robot state stream failed: {type(err).__name__}: {err}")

    def _poll_state(self) -> None:
        period = min(0.02, self.safety.state_timeout_s / 4)
        while not self._closing.is_set():
            try:
                joints = self.state_client.get_robot_state(timeout=self.safety.state_timeout_s).kinematic_state
            except Exception as err:
                self._fail(f"robot state request failed: {type(err).__name__}: {err}")
                return
            js = joints.joint_states
            state = JointState(
                np.array([j.position.value for j in js]),
                np.array([j.velocity.value for j in js]),
                np.array([j.load.value for j in js]),
                time.perf_counter(),
            )
            with self._state_lock:
                self._latest = state
            time.sleep(period)

    def _watch_estop(self) -> None:
        from bosdyn.api import estop_pb2

        while not self._closing.wait(self.safety.estop_poll_s):
            try:
                level = self.estop_client.get_status(timeout=max(4 * self.safety.estop_poll_s, 0.2)).stop_level
            except Exception as err:
                self._fail(f"E-stop status unavailable: {type(err).__name__}: {err}")
                return
            if level != estop_pb2.ESTOP_LEVEL_NONE:
                self._fail(f"E-stop ({estop_pb2.EstopStopLevel.Name(level)})")
                return

    # ------------------------------------------------------------------------- Link
    def state(self) -> JointState:
        with self._state_lock:
            return self._latest

    def failure(self) -> str | None:
        return self._failure

    def send(self, setpoint: Setpoint, joints: np.ndarray, tick: int) -> None:
        if tick == 0:
            state = self.state()
            self._hold, self._load0 = state.position.copy(), state.load.copy()
        if self.mode == "joint-stream":
            self._queue.put(self._joint_request(setpoint, tick))
            if tick == 0:
                self._start_stream()
        elif tick in self._segment_starts():
            self._arm_segment(tick)

    def _joint_request(self, setpoint: Setpoint, tick: int):
        from bosdyn.api import robot_command_pb2
        from bosdyn.util import set_timestamp_from_now

        n, s, sdk = self.n_joints, setpoint.gain_scale, self.dep.sdk_index[self.joints]
        position, load = self._hold[:n].copy(), self._load0[:n].copy()
        kinds = [SPOT_JOINTS[i].rpartition(".")[2] for i in range(n)]
        kp = np.array([HOLD_GAINS[k][0] for k in kinds])
        kd = np.array([HOLD_GAINS[k][1] for k in kinds])
        position[sdk] = setpoint.positions[self.joints]
        load[sdk] = (1.0 - s) * load[sdk] + s * setpoint.load[self.joints]
        kp[sdk], kd[sdk] = self.dep.kp[self.joints], self.dep.kv[self.joints]
        request = robot_command_pb2.JointControlStreamRequest()
        request.header.client_name = "jacta-deploy-spot"
        set_timestamp_from_now(request.header.request_timestamp)
        command = request.joint_command
        command.position.extend(position.tolist())
        command.velocity.extend([0.0] * n)
        command.load.extend(load.tolist())
        command.gains.k_q_p.extend((s * kp).tolist())
        command.gains.k_qd_p.extend((s * kd).tolist())
        command.end_time.CopyFrom(
            self.robot.time_sync.robot_timestamp_from_local_secs(time.time() + self.safety.command_horizon_s)
        )
        command.velocity_safety_limit.value = self.safety.velocity_limit
        command.user_command_key = tick + 1
        return request

    def _requests(self) -> Iterator:
        while True:
            request = self._queue.get()
            if request is None:
                return
            self._sent += 1
            yield request

    def _start_stream(self) -> None:
        from bosdyn.client.robot_command import RobotCommandBuilder, RobotCommandStreamingClient

        client = self.robot.ensure_client(RobotCommandStreamingClient.default_service_name)

        def stream() -> None:
            try:
                response = client.send_joint_control_commands(self._requests())
                self._fail(f"robot closed the command stream: {response.message or response.status}")
            except Exception as err:
                self._fail(f"command stream failed: {type(err).__name__}: {err}")

        self._stream_thread = threading.Thread(target=stream, daemon=True)
        self._stream_thread.start()
        deadline = time.perf_counter() + self.connection.timeout_s
        while self._sent == 0 and self._failure is None and time.perf_counter() < deadline:
            time.sleep(0.001)
        self.command_client.robot_command(RobotCommandBuilder.joint_command(), timeout=self.connection.timeout_s)
        self._log("joint control active")

    def _segment_starts(self) -> set[int]:
        sch = self.schedule
        actions = range(sch.policy_start, sch.total - sch.n_hold, sch.ticks_per_action)
        return {0, sch.n_ramp, *actions, sch.total - sch.n_hold}

    def _arm_segment(self, tick: int) -> None:
        """One ArmJointMoveCommand through this segment's setpoints (and the gripper's last one)."""
        from bosdyn.client.robot_command import RobotCommandBuilder

        ends = [*sorted(t for t in self._segment_starts() if t > tick), self.schedule.total]
        points = self.schedule.preview(tick, ends[0] - tick)[:, self.joints]
        keep = np.unique(np.linspace(0, len(points) - 1, min(len(points), ARM_POINTS)).round().astype(int))
        sdk = list(self.dep.sdk_index[self.joints])
        full = np.repeat(self._hold[None, 12:19], len(keep), axis=0)
        full[:, [i - 12 for i in sdk]] = points[keep]
        times = ((keep + 1) / self.schedule.rate).tolist()
        command = RobotCommandBuilder.arm_joint_move_helper(
            joint_positions=full[:, :6].tolist(), times=times, max_vel=self.safety.velocity_limit
        )
        if 18 in sdk:
            command = RobotCommandBuilder.claw_gripper_open_angle_command(full[-1, 6], build_on_command=command)
        end = time.time() + times[-1] + self.safety.command_horizon_s
        self.command_client.robot_command(command, end_time_secs=end, timeout=self.connection.timeout_s)

    # ------------------------------------------------------------------------- stop
    def close(self) -> None:
        """End the stream, sit and power off safely (unless E-stopped), return the lease. Never raises."""
        self._closing.set()
        self._queue.put(None)
        if self._stream_thread is not None:
            self._stream_thread.join(timeout=2.0)
        self.stream_closed_at = time.time()
        self._log("command stream closed")
        robot = getattr(self, "robot", None)
        try:
            if self._keepalive is not None and robot.is_powered_on(timeout=self.connection.timeout_s):
                robot.power_off(cut_immediately=False, timeout_sec=20)
                self._log("sat down and powered off")
        except Exception as err:
            self._log(f"safe power off failed: {type(err).__name__}: {err}")
        finally:
            if self._keepalive is not None:
                self._keepalive.shutdown()
                self._log("lease returned")
            if self._state_call is not None:
                self._state_call.cancel()
            for thread in self._threads:
                thread.join(timeout=1.0)
            if robot is not None and robot._time_sync_thread is not None:
                robot.time_sync.stop()


# ----------------------------------------------------------------------------- the loop
def _p99(x: np.ndarray) -> float:
    return float(np.quantile(x, 0.99))


class Stop(Exception):
    """The watchdog stops the run; the message says why."""


def observation(dep: Deployment, q: np.ndarray, qd: np.ndarray, objects: ObjectState) -> torch.Tensor:
    """Policy input s = (qpos, qvel) [nq + nv] from policy joints q, q̇ [nu] and the object joints' state."""
    task, m = dep.task, dep.task.mj_model
    qpos, qvel = np.zeros(task.nq), np.zeros(task.nv)
    qpos[task.robot_qpos.numpy()], qvel[task.robot_dofs.numpy()] = q, qd
    for name in task.spec.object_joints:
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
        qpos[task.layout.qpos_of(j)], qvel[task.layout.dofs_of(j)] = objects.qpos[name], objects.qvel[name]
    return torch.from_numpy(np.concatenate((qpos, qvel))).float()


def goal_ratio(dep: Deployment, obs: torch.Tensor, start: torch.Tensor) -> float:
    """d(s, s_g) / d(s_0, s_g) of Eq. 1 (success when <= the task's threshold)."""
    task = dep.task
    nq = task.nq
    goal_q, goal_v = task.goal_qpos[None], task.goal_qvel[None]

    def distance(s: torch.Tensor) -> float:
        return float(weighted_distance(task, s[None, :nq], s[None, nq:], goal_q, goal_v)[0])

    return distance(obs) / max(distance(start), 1e-9)


def run(
    dep: Deployment,
    schedule: Schedule,
    links: list[Link],
    objects: Twin | UdpObjects,
    safety: Safety,
    twin: Twin | None,
    twin_is_robot: bool,
) -> dict:
    """The control loop at ``schedule.rate`` Hz until the schedule ends or the watchdog stops it.

    ``twin`` is stepped every tick: with every setpoint when it is the robot (dry run), else (the
    object source ``sim`` beside a real robot) holding the task's start pose until the policy's
    first action, since the robot's ramp and move start from its own pose. Returns the run's
    summary (no link is closed here).
    """
    goal = torch.cat((dep.task.goal_qpos, dep.task.goal_qvel))
    period = 1.0 / schedule.rate
    lateness, policy_s, summary = [], [], {"stop_reason": None}
    obs = start_obs = None
    tick = 0

    def measured() -> tuple[np.ndarray, np.ndarray]:
        q, qd = np.zeros(dep.nu), np.zeros(dep.nu)
        now = time.perf_counter()
        for i, link in enumerate(links):
            reason = link.failure()
            if reason is not None:
                raise Stop(reason)
            state, joints = link.state(), dep.joints_of(i)
            age = now - state.received
            if age > safety.state_timeout_s:
                raise Stop(f"joint state of robot {i} is {age * 1e3:.0f} ms old")
            q[joints] = state.position[dep.sdk_index[joints]]
            qd[joints] = state.velocity[dep.sdk_index[joints]]
        if not (np.isfinite(q).all() and np.isfinite(qd).all()):
            raise Stop("non-finite joint state")
        return q, qd

    def object_state() -> ObjectState:
        try:
            state = objects.objects()
        except DeployError as err:
            raise Stop(str(err)) from err
        age = time.perf_counter() - state.received
        if age > safety.object_timeout_s:
            raise Stop(f"object pose is {age * 1e3:.0f} ms old" if math.isfinite(age) else "no object pose yet")
        values = [*state.qpos.values(), *state.qvel.values()]
        if not all(np.isfinite(v).all() for v in values):
            raise Stop("non-finite object pose")
        return state

    try:
        q, qd = measured()
        schedule.begin(q)
        t0 = time.perf_counter()
        for tick in range(schedule.total):
            deadline = t0 + tick * period
            pause = deadline - time.perf_counter()
            if pause > 0:
                time.sleep(pause)
            lateness.append(time.perf_counter() - deadline)
            q, qd = measured()
            if schedule.is_action_start(tick):
                started = time.perf_counter()
                obs = observation(dep, q, qd, object_state())
                start_obs = obs if start_obs is None else start_obs
                action = dep.policy(obs, goal).numpy().astype(np.float64)
                if not np.isfinite(action).all():
                    raise Stop("non-finite policy output")
                schedule.start_action(q, action)
                policy_s.append(time.perf_counter() - started)
            setpoint = schedule.setpoint(tick)
            behind = time.perf_counter() - deadline
            if behind > safety.command_horizon_s:  # the robot has stopped itself: do not resume
                raise Stop(f"control loop stalled for {behind * 1e3:.0f} ms")
            for i, link in enumerate(links):
                link.send(setpoint, dep.joints_of(i), tick)
            if twin is not None:
                following = twin_is_robot or setpoint.phase in ("policy", "hold")
                twin.step(setpoint.positions if following else schedule.start)
        q, qd = measured()
        obs = observation(dep, q, qd, object_state())
    except Stop as stop:
        summary["stop_reason"] = str(stop)
    except KeyboardInterrupt:
        summary["stop_reason"] = "interrupted (Ctrl-C)"
    summary["stopped_at"] = time.time()
    late = np.array(lateness) if lateness else np.zeros(1)
    ratio = goal_ratio(dep, obs, start_obs) if obs is not None and start_obs is not None else None
    summary.update(
        completed=summary["stop_reason"] is None,
        ticks=len(lateness),
        planned_ticks=schedule.total,
        actions=len(policy_s),
        rate_hz=schedule.rate,
        goal_distance_ratio=ratio,
        success=ratio is not None and ratio <= dep.task.spec.success_threshold,
        tick_lateness_ms={k: 1e3 * float(f(late)) for k, f in (("mean", np.mean), ("p99", _p99), ("max", np.max))},
        overruns=int((late > period).sum()),
        policy_ms={"mean": 1e3 * float(np.mean(policy_s or [0.0])), "max": 1e3 * float(np.max(policy_s or [0.0]))},
        clamped_messages=schedule.clamped,
    )
    return summary


# ----------------------------------------------------------------------------- command line
def auto_posture(dep: Deployment) -> Literal["stand", "sit"]:
    """``sit`` when the task starts with every driven knee folded beyond -2.2 rad (Spot sits near
    -2.6 rad and stands near -1.5 rad), else ``stand``; arm-only tasks stand."""
    knees = [i for i, j in enumerate(dep.sdk_index) if SPOT_JOINTS[j].endswith(".kn")]
    start = dep.task.start_qpos.numpy()[dep.task.robot_qpos.numpy()]
    return "sit" if knees and (start[knees] < -2.2).all() else "stand"


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--checkpoint", required=True, type=Path, help="jacta-train run folder (or its checkpoint.pt)")
    p.add_argument(
        "--hostname",
        action="append",
        type=parse_hostname,
        default=[],
        help="robot address [PREFIX=]HOST[:PORT]; one per robot prefix of a multi-robot task (needed with --execute)",
    )
    p.add_argument("--rate-hz", type=float, default=100.0, help="command stream rate, Hz")
    p.add_argument(
        "--object-source", default="sim", help="udp://HOST:PORT (motion-capture JSON packets) or sim (the twin)"
    )
    p.add_argument("--execute", action="store_true", help="drive the robot (default: dry run on the twin)")
    p.add_argument("--mode", choices=("joint-stream", "arm-trajectory"), default="joint-stream")
    p.add_argument("--posture", choices=("auto", "stand", "sit"), default="auto")
    p.add_argument("--actions", type=int, default=None, help="policy actions to run (default: the task horizon)")
    p.add_argument("--port", type=int, default=443, help="robot gRPC port")
    p.add_argument("--robot-cert", type=Path, default=None, help="CA certificate of the robot (default: bosdyn's)")
    p.add_argument("--out", type=Path, default=None, help="report folder (default RUN_DIR/deploy/<mode>_<time>)")
    for f in dataclasses.fields(Safety):
        p.add_argument(f"--{f.name.replace('_', '-')}", type=float, default=f.default, dest=f.name)
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> dict:
    """Run the CLI; returns the summary it writes to ``<out>/summary.json``."""
    args = parse_args(argv)
    torch.set_num_threads(1)  # a 4 x 256 MLP: one thread is fastest, and the loop keeps its jitter low
    safety = Safety(**{f.name: getattr(args, f.name) for f in dataclasses.fields(Safety)})
    if args.execute and not args.hostname:
        raise DeployError("--execute needs --hostname")
    policy = load_policy(args.checkpoint)
    robots = [r.prefix for r in args.hostname] if args.execute else None
    dep = prepare(policy, robots, safety)
    schedule = Schedule(dep, args.rate_hz, safety, args.actions or dep.task.horizon)
    twin = Twin(dep, args.rate_hz) if args.object_source == "sim" or not args.execute else None
    label = "execute" if args.execute else "dry_run"
    run_dir = args.checkpoint if args.checkpoint.is_dir() else args.checkpoint.parent
    out = args.out or run_dir / "deploy" / f"{label}_{time.strftime('%Y%m%d_%H%M%S')}"
    out.mkdir(parents=True, exist_ok=True)
    objects = twin if args.object_source == "sim" else UdpObjects(dep, args.object_source)
    links: list = []
    stop_signals = (signal.SIGINT, signal.SIGTERM)
    previous = {sig: signal.getsignal(sig) for sig in stop_signals}
    if threading.current_thread() is threading.main_thread():
        for sig in stop_signals:  # Ctrl-C and SIGTERM stop the loop even where the parent ignored SIGINT
            signal.signal(sig, signal.default_int_handler)
    try:
        if args.execute:
            user, password = credentials()
            connection = Connection(port=args.port, cert=args.robot_cert, username=user, password=password)
            posture = auto_posture(dep) if args.posture == "auto" else args.posture
            for i, robot in enumerate(args.hostname):
                links.append(SpotLink(robot, dep, i, schedule, safety, connection, args.mode, posture))
                links[-1].connect()
            for link in links:
                link.take_over()
            summary = run(dep, schedule, links, objects, safety, twin, twin_is_robot=False)
        else:
            links += [TwinLink(twin, dep, safety, i) for i in range(len(dep.robots))]
            summary = run(dep, schedule, links, objects, safety, twin, twin_is_robot=True)
            names = policy.metadata["robot_joints"]
            stream = {
                prefix or "spot": {"joints": [names[j] for j in link.joints], "messages": link.record}
                for prefix, link in zip(dep.robots, links, strict=True)
            }
            write_json(out / "stream.json", stream)
    finally:
        for link in links:
            if isinstance(link, SpotLink):
                link.close()
        if isinstance(objects, UdpObjects):
            objects.close()
        if threading.current_thread() is threading.main_thread():
            for sig, handler in previous.items():
                signal.signal(sig, handler)
    summary.update(
        mode=label,
        task=dep.task.name,
        checkpoint=str(policy.path),
        robots=[dataclasses.asdict(r) for r in args.hostname],
        held_joints=[
            {
                "robot": r,
                "joints": [n for i, n in enumerate(SPOT_JOINTS) if i not in set(dep.sdk_index[dep.joints_of(k)])],
            }
            for k, r in enumerate(dep.robots)
        ],
        safety=dataclasses.asdict(safety),
        events={link.spec.prefix or "spot": link.events for link in links if isinstance(link, SpotLink)},
        stream_closed_at=[link.stream_closed_at for link in links if isinstance(link, SpotLink)],
    )
    write_json(out / "summary.json", summary)
    status = "completed" if summary["completed"] else f"stopped: {summary['stop_reason']}"
    print(
        f"{label} {status}; {summary['ticks']} ticks at {args.rate_hz:g} Hz, {summary['actions']} actions, "
        f"success={summary['success']} (d/d0 = {summary['goal_distance_ratio']}), "
        f"lateness p99 {summary['tick_lateness_ms']['p99']:.2f} ms; report in {out}",
        flush=True,
    )
    return summary


if __name__ == "__main__":
    try:
        sys.exit(0 if main()["completed"] else 1)
    except DeployError as err:
        sys.exit(f"deploy_spot: {err}")
