"""Joint and object state as the control loop reads it, and the MuJoCo twin that stands in for the robots
in a dry run (and can be the object source)."""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from typing import Any, Protocol

import mujoco
import numpy as np

from jacta_rl.deploy.deployment import SPOT_JOINTS, Deployment
from jacta_rl.deploy.errors import DeployError
from jacta_rl.deploy.guard import CommandGuard, command_range
from jacta_rl.deploy.schedule import Setpoint
from jacta_rl.deploy.settings import Safety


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
    """One robot (or its twin) as the loop sees it. Each tick the loop builds every robot's command (checked
    by its guard, raising ``UnsafeCommand``) before it sends any."""

    def state(self) -> JointState: ...

    def command(self, setpoint: Setpoint, tick: int) -> Any: ...

    def send(self, command: Any, tick: int) -> None: ...

    def failure(self) -> str | None: ...


def twin_rates(timestep: float, action_time_step: float) -> list[float]:
    """Command rates, Hz, fastest first, whose tick is a whole number k of physics steps ``timestep`` (s) and that
    give a whole number of ticks per action of ``action_time_step`` s: 1 / (k timestep) for k dividing the
    physics steps of an action."""
    steps = round(action_time_step / timestep)
    return [1.0 / (k * timestep) for k in range(1, steps + 1) if steps % k == 0]


class Twin:
    """The task's MuJoCo model driven by the loop's setpoints: the dry run's robot, or the object source
    ``sim``. Each tick holds the setpoint as the actuators' ctrl for ``1 / rate_hz`` s of physics."""

    def __init__(self, dep: Deployment, rate_hz: float):
        task = dep.task
        substeps = 1.0 / (rate_hz * task.timestep)
        if abs(substeps - round(substeps)) > 1e-6 or round(substeps) < 1:
            raise DeployError(
                f"--rate-hz {rate_hz:g}: the twin (the dry run, --object-source sim) steps whole physics steps of "
                f"{task.timestep:g} s, so each tick must last a whole number of them: give one of "
                f"{', '.join(f'{r:g}' for r in twin_rates(task.timestep, task.action_time_step)[:5])}, ... Hz"
            )
        self.dep, self.rate, self.substeps = dep, rate_hz, round(substeps)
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

    def command(self, setpoint: Setpoint, tick: int) -> dict:
        """The message this robot would be sent (policy joints only), checked by the guard."""
        joints, s = self.joints, setpoint.gain_scale
        if tick == 0:
            start = self.state().position[self.dep.sdk_index[joints]]
            lower, upper = command_range(self.dep, joints, start)
            speed = np.full(joints.size, self.safety.max_joint_speed)
            names = [self.dep.policy.metadata["robot_joints"][j] for j in joints]
            self.guard = CommandGuard(
                names, lower, upper, speed, self.dep.kp[joints], self.dep.kv[joints], start, self.safety
            )
        message = {
            "tick": tick,
            "phase": setpoint.phase,
            "position": setpoint.positions[joints].tolist(),
            "load_at_full_gain": setpoint.load[joints].tolist(),
            "k_q_p": (s * self.dep.kp[joints]).tolist(),
            "k_qd_p": (s * self.dep.kv[joints]).tolist(),
            "end_time_ahead_s": self.safety.command_horizon_s,
            "velocity_safety_limit": self.safety.velocity_limit,
        }
        self.guard.check(
            np.array(message["position"]),
            1.0 / self.twin.rate,
            kp=np.array(message["k_q_p"]),
            kd=np.array(message["k_qd_p"]),
            load=np.array(message["load_at_full_gain"]),
            velocity_limit=message["velocity_safety_limit"],
            ahead_s=message["end_time_ahead_s"],
        )
        return message

    def send(self, command: dict, tick: int) -> None:
        self.record.append(command)

    def failure(self) -> str | None:
        return None
