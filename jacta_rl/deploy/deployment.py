"""The deployment plan: the checkpoint checked against its task, its joints mapped onto Spot SDK joints
and robots, the MJCF gains and the command limits; the robots' addresses."""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from jacta_rl.deploy.errors import DeployError
from jacta_rl.deploy.settings import Safety
from jacta_rl.policy import Policy
from jacta_warp.task import Task, load_task

SPOT_JOINTS = (
    *(f"{leg}.{j}" for leg in ("fl", "fr", "hl", "hr") for j in ("hx", "hy", "kn")),
    *(f"arm0.{j}" for j in ("sh0", "sh1", "el0", "el1", "wr0", "wr1", "f1x")),
)
"""Spot's joints in the SDK's streaming order (``bosdyn.api.spot.spot_constants_pb2.JOINT_INDEX_*``)."""
ARM_JOINTS = SPOT_JOINTS[12:18]
"""The six joints of ``ArmJointPosition`` (sh0 .. wr1); the gripper arm0.f1x is a separate command."""


@dataclass(frozen=True)
class Robot:
    """One Spot: the prefix of its joints in the task (``""`` for single-robot tasks) and its address."""

    prefix: str
    hostname: str
    port: int | None = None
    """gRPC port (None: ``--port``)."""


def parse_hostname(value: str) -> Robot:
    """``[PREFIX=]HOST[:PORT]``, PREFIX without its trailing slash (e.g. ``spot1=192.168.80.3``).

    Raises ``ValueError`` for an empty host or a port that is not a whole number in 1..65535.
    """
    prefix, _, address = value.rpartition("=")
    host, colon, port = address.rpartition(":")
    if not colon:
        host, port = address, ""
    if not host:
        raise ValueError(f"{value!r} names no host (expected [PREFIX=]HOST[:PORT])")
    if port and not (port.isdigit() and 1 <= int(port) <= 65535):
        raise ValueError(f"{value!r}: port {port!r} is not a whole number in 1..65535")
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
