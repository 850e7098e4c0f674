"""Tasks: an MJCF model plus the planner's and learner's view of it (``envs/<name>/task.yaml``).

The file format is described in ``docs/task_format.md``. ``load_task`` validates everything against
the compiled MuJoCo model, so a wrong joint name, site name or vector length fails at load time with
the file and key in the message.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import mujoco
import numpy as np
import torch

from jacta_warp.config import ConfigError, Validated, bounded, parse, read_yaml_mapping
from jacta_warp.state import JointLayout, normalize_quaternions, state_difference
from jacta_warp.task_checks import (
    check_inside,
    check_model_finite,
    check_position_servo,
    check_qpos_box,
    check_state,
    check_timestep,
)
from jacta_warp.task_digest import task_digest

ENVS_DIR_VARIABLE = "JACTA_ENVS"
SEED_LIMIT = 2**63
"""Distribution seeds and the streams of ``Task.goal_generator``/``start_generator`` lie in [0, 2**63): the
goals' seed mix is one-to-one there (a seed of 2**63 would draw seed 0's goals again)."""
_START_STREAM = 0x5354415254
"""Tags the entropy of ``Task.start_generator`` (ASCII "START"), so its seeds differ from goal seeds."""
_REPO_ENVS = Path(__file__).resolve().parent.parent / "envs"


# ----------------------------------------------------------------------------- task.yaml schema
@dataclass(frozen=True, kw_only=True)
class StateSpec:
    qpos: list[float]
    """Joint positions, length nq (quaternions w, x, y, z)."""
    qvel: list[float]
    """Joint velocities, length nv."""


@dataclass(frozen=True, kw_only=True)
class StateBoundsSpec:
    qpos_lower: list[float]
    qpos_upper: list[float]
    qvel_lower: list[float]
    qvel_upper: list[float]


@dataclass(frozen=True, kw_only=True)
class QposBoxSpec(Validated):
    """A box of joint positions that states are drawn from uniformly."""

    qpos_lower: list[float]
    """Lower corner, length nq (a quaternion's components are drawn in the box, then normalised:
    ``normalize_quaternions``)."""
    qpos_upper: list[float]
    seed: int = bounded(0, ge=0, lt=SEED_LIMIT)
    """Base seed of the draws; a search adds its own stream (``Task.goal_generator``, ``Task.start_generator``)."""


@dataclass(frozen=True, kw_only=True)
class GoalDistributionSpec(QposBoxSpec):
    """Goals drawn uniformly from a box of joint positions (velocities: ``goal.qvel``)."""


@dataclass(frozen=True, kw_only=True)
class StartDistributionSpec(QposBoxSpec):
    """Starts drawn uniformly from a box of joint positions (velocities: ``start.qvel``)."""


@dataclass(frozen=True, kw_only=True)
class ObjectBoundsSpec(Validated):
    """Where the object may be for the planner: a box over the object joints' qpos (their order in qpos; a free
    joint's x, y, z, then its quaternion w, x, y, z). A node whose object leaves it is invalid (never selected,
    never counted as progress), as one that leaves the sanity bounds is."""

    qpos_lower: list[float]
    qpos_upper: list[float]


@dataclass(frozen=True, kw_only=True)
class DistanceWeightsSpec(Validated):
    """Diagonal of Q_d in tangent space, per group of dofs; not all zero."""

    robot_position: list[float] = bounded(ge=0)
    robot_velocity: list[float] = bounded(ge=0)
    object_position: list[float] = bounded(ge=0)
    object_velocity: list[float] = bounded(ge=0)


@dataclass(frozen=True, kw_only=True)
class ProximitySensorSpec:
    robot_site: str
    object_site: str


@dataclass(frozen=True, kw_only=True)
class ProximitySpec(Validated):
    sensors: list[ProximitySensorSpec]
    weight: float = bounded(ge=0)
    """Q_p = weight * I."""


@dataclass(frozen=True, kw_only=True)
class ActionSpec(Validated):
    time_step: float = bounded(0.4, gt=0)
    """Base action step Δt_a, s."""
    control_substeps: int = bounded(1, ge=1)
    """Physics steps per update of the first-order-hold position reference."""
    magnitude: list[float] = bounded(gt=0)
    """Maximum relative command α_max per actuator, joint units (m or rad)."""
    multi_step: Literal["ramp", "retarget"] = "ramp"
    """How a k-step action commands its k base steps: ``ramp`` moves the reference once, from the last
    setpoint to q_robot(start) + a over all k steps; ``retarget`` re-aims every base step at
    q_robot(now) + a, ramping from the last setpoint over that step, so it commands up to k a in total
    (the public reference's end mode "relative to current state")."""


@dataclass(frozen=True, kw_only=True)
class PlannerSpec(Validated):
    action_distribution: list[float] = bounded(default_factory=lambda: [1.0, 1.0, 1.0, 1.0], ge=0)
    """p_a over (random, continuation, proximity, goal-directed)."""


@dataclass(frozen=True, kw_only=True)
class LearningSpec(Validated):
    epochs: int = bounded(150, ge=1)


@dataclass(frozen=True, kw_only=True)
class SanitySpec(Validated):
    max_abs_qpos: float = bounded(100.0, gt=0)
    max_abs_qvel: float = bounded(1000.0, gt=0)


@dataclass(frozen=True, kw_only=True)
class CapacitySpec(Validated):
    """Per-world contact and constraint capacity of the batched simulator."""

    nconmax: int = bounded(ge=1)
    njmax: int = bounded(ge=1)


@dataclass(frozen=True, kw_only=True)
class TaskSpec(Validated):
    robot_joints: list[str]
    object_joints: list[str]
    start: StateSpec
    """The nominal start; with ``start_distribution`` it lies in that box, and searches and episodes draw theirs."""
    start_distribution: StartDistributionSpec | None = None
    goal: StateSpec
    """The nominal goal; with ``goal_distribution`` it lies in that box, and searches and episodes draw theirs."""
    goal_distribution: GoalDistributionSpec | None = None
    state_bounds: StateBoundsSpec
    """Box of goal sampling; the task goal lies inside it (the start may lie outside)."""
    object_bounds: ObjectBoundsSpec | None = None
    """Box the object must stay in for a planner node to be valid (e.g. a cube that must stay on the hand)."""
    distance_weights: DistanceWeightsSpec
    proximity: ProximitySpec
    reachability_weight: float = bounded(ge=0)
    action: ActionSpec
    horizon: int = bounded(ge=1)
    success_threshold: float = bounded(0.05, gt=0, lt=1)
    """ε of Eq. 1: success when d(s, s_g) / d(s_0, s_g) <= ε."""
    model: str = "scene.xml"
    planner: PlannerSpec = field(default_factory=PlannerSpec)
    learning: LearningSpec = field(default_factory=LearningSpec)
    sanity: SanitySpec = field(default_factory=SanitySpec)
    capacity: CapacitySpec | None = None


# ----------------------------------------------------------------------------- the validated task
@dataclass(frozen=True, eq=False)
class Task:
    """A validated task. Index tensors are int64 on the CPU; vectors are float32 on the CPU."""

    name: str
    folder: Path
    spec: TaskSpec
    mj_model: mujoco.MjModel
    layout: JointLayout
    robot_qpos: torch.Tensor
    """[nu] qpos address of each actuated robot joint, in action order."""
    robot_dofs: torch.Tensor
    """[n_robot_dof] dof addresses of the robot joints."""
    object_qpos: torch.Tensor
    """[n_object_q] qpos addresses of the object joints."""
    object_dofs: torch.Tensor
    """[n_object_dof] dof addresses of the object joints."""
    actuators: torch.Tensor
    """[nu] actuator id driving each robot joint, in action order."""
    ctrl_lower: torch.Tensor
    """[nu] lower bound of the absolute position command."""
    ctrl_upper: torch.Tensor
    """[nu] upper bound of the absolute position command."""
    action_magnitude: torch.Tensor
    """[nu] α_max, relative command units."""
    distance_weights: torch.Tensor
    """[2 nv] diagonal of Q_d over the tangent state (dq, dqvel)."""
    sensor_sites: torch.Tensor
    """[n_sensors, 2] (robot site id, object site id)."""
    start_qpos: torch.Tensor
    start_qvel: torch.Tensor
    goal_qpos: torch.Tensor
    goal_qvel: torch.Tensor
    qpos_lower: torch.Tensor
    qpos_upper: torch.Tensor
    qvel_lower: torch.Tensor
    qvel_upper: torch.Tensor
    goal_lower: torch.Tensor | None
    """[nq] lower corner of the goal distribution's box, or None (every goal is the nominal goal)."""
    goal_upper: torch.Tensor | None
    start_lower: torch.Tensor | None
    """[nq] lower corner of the start distribution's box, or None (every start is the nominal start)."""
    start_upper: torch.Tensor | None
    object_lower: torch.Tensor | None
    """[n_object_q] lower corner of ``object_bounds`` over the object's qpos, or None (no bound but the sanity one)."""
    object_upper: torch.Tensor | None
    digest: str
    """SHA-256 of task.yaml and the model's files (``jacta_warp.task_digest``): what data made with it records."""

    def to(self, device: str | torch.device) -> Task:
        """The same task with every tensor on ``device`` (hot loops then never copy them)."""
        moved = {
            f.name: getattr(self, f.name).to(device)
            for f in dataclasses.fields(self)
            if isinstance(getattr(self, f.name), torch.Tensor)
        }
        return dataclasses.replace(self, layout=self.layout.to(device), **moved)

    @property
    def nq(self) -> int:
        return self.mj_model.nq

    def object_inside(self, qpos: torch.Tensor) -> torch.Tensor:
        """[...] bool: the object's qpos of states [..., nq] lies in ``object_bounds`` (all True without them)."""
        if self.object_lower is None:
            return torch.ones(qpos.shape[:-1], dtype=torch.bool, device=qpos.device)
        obj = qpos[..., self.object_qpos]
        return ((obj >= self.object_lower) & (obj <= self.object_upper)).all(dim=-1)

    @property
    def nv(self) -> int:
        return self.mj_model.nv

    @property
    def nu(self) -> int:
        return int(self.actuators.numel())

    @property
    def n_sensors(self) -> int:
        return int(self.sensor_sites.shape[0])

    @property
    def timestep(self) -> float:
        """Physics step, s."""
        return float(self.mj_model.opt.timestep)

    @property
    def action_time_step(self) -> float:
        return self.spec.action.time_step

    @property
    def control_substeps(self) -> int:
        return self.spec.action.control_substeps

    @property
    def control_steps(self) -> int:
        """Updates of the position reference per base action step."""
        return round(self.action_time_step / (self.timestep * self.control_substeps))

    @property
    def physics_steps_per_action(self) -> int:
        return self.control_steps * self.control_substeps

    @property
    def horizon(self) -> int:
        return self.spec.horizon

    @property
    def has_goal_distribution(self) -> bool:
        return self.goal_lower is not None

    def goal_generator(self, stream: int, device: str | torch.device = "cpu") -> torch.Generator:
        """The random generator of one consumer's goals (a search's seed, an env's seed): seeded by the
        distribution's seed and ``stream``, so the same search or env draws the same goals again."""
        base = self.spec.goal_distribution.seed if self.spec.goal_distribution else 0
        stream = as_seed(stream, "stream")
        return torch.Generator(device).manual_seed((base * 1_000_003 + stream) % SEED_LIMIT)

    def sample_goals(self, n: int, generator: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
        """``n`` goals from the goal distribution: qpos [n, nq], qvel [n, nv] on ``generator``'s device.

        Uniform in the ``goal_distribution`` box (quaternions normalised), velocities ``goal.qvel``;
        without a distribution the nominal goal ``n`` times, drawing no random numbers.
        """
        return self._sample_box(
            "sample_goals", n, generator, self.goal_lower, self.goal_upper, self.goal_qpos, self.goal_qvel
        )

    @property
    def has_start_distribution(self) -> bool:
        return self.start_lower is not None

    def start_generator(self, stream: int, device: str | torch.device = "cpu") -> torch.Generator:
        """The random generator of one search's starts (stream: its seed), seeded by the distribution's seed
        and ``stream`` through a hash, so the same search draws the same starts again and they are independent
        of its goals (``goal_generator``'s seed for the same stream would repeat the goals' uniform numbers)."""
        base = self.spec.start_distribution.seed if self.spec.start_distribution else 0
        stream = as_seed(stream, "stream")
        seed = int(np.random.SeedSequence((base, stream, _START_STREAM)).generate_state(1, np.uint64)[0])
        return torch.Generator(device).manual_seed(seed % SEED_LIMIT)

    def sample_starts(self, n: int, generator: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
        """``n`` starts from the start distribution: qpos [n, nq], qvel [n, nv] on ``generator``'s device.

        Uniform in the ``start_distribution`` box (quaternions normalised), velocities ``start.qvel``;
        without a distribution the nominal start ``n`` times, drawing no random numbers.
        """
        return self._sample_box(
            "sample_starts", n, generator, self.start_lower, self.start_upper, self.start_qpos, self.start_qvel
        )

    def _sample_box(
        self,
        caller: str,
        n: int,
        generator: torch.Generator,
        lower: torch.Tensor | None,
        upper: torch.Tensor | None,
        qpos: torch.Tensor,
        qvel: torch.Tensor,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """qpos [n, nq] uniform in [lower, upper] (quaternions normalised; ``qpos`` itself if no box), qvel [n, nv]."""
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 0:
            raise ValueError(f"Task.{caller}: n must be an integer >= 0, got {n!r}")
        n, device = int(n), generator.device
        qvel = qvel.to(device).expand(n, -1).clone()
        if lower is None:
            return qpos.to(device).expand(n, -1).clone(), qvel
        lower, upper = lower.to(device), upper.to(device)
        u = torch.rand(n, self.nq, generator=generator, device=device)
        return normalize_quaternions(self.layout, lower + u * (upper - lower)), qvel


def as_seed(value: int, what: str, limit: int = SEED_LIMIT) -> int:
    """``value`` (a seed or random stream) as an int, refused unless an integer (Python's or NumPy's) in
    [0, limit), ``limit`` a power of two: outside it a stream would silently draw another's goals or starts
    (2**63 those of 0, -1 those of 2**64 - 1), or torch's generator would fail deep inside."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or not 0 <= value < limit:
        raise ValueError(f"{what} must be an integer in [0, 2**{limit.bit_length() - 1}), got {value!r}")
    return int(value)


def site_joints(m: mujoco.MjModel, site: int) -> set[int]:
    """The joints that move site ``site``: those of its body and of every body above it."""
    joints, body = set(), int(m.site_bodyid[site])
    while body > 0:
        start = int(m.body_jntadr[body])
        joints |= set(range(start, start + int(m.body_jntnum[body])))
        body = int(m.body_parentid[body])
    return joints


def envs_dir() -> Path:
    """Folder holding one sub-folder per task: ``$JACTA_ENVS`` or the repository's ``envs/``."""
    return Path(os.environ.get(ENVS_DIR_VARIABLE, _REPO_ENVS))


def available_tasks() -> list[str]:
    root = envs_dir()
    if not root.is_dir():
        return []
    return sorted(p.name for p in root.iterdir() if (p / "task.yaml").is_file())


def as_task(task: Task | str) -> Task:
    """``task`` itself, or the task of that name (``load_task``); anything else is a ``TypeError`` naming it."""
    if isinstance(task, Task):
        return task
    if isinstance(task, str):
        return load_task(task)
    raise TypeError(f"expected a Task or a task name, got {type(task).__name__} {task!r}")


def _unknown_task(name: str, why: str) -> ValueError:
    shown = name if len(name) <= 80 else f"{name[:60]}... ({len(name)} characters)"
    return ValueError(f"unknown task {shown!r}: {why} (available tasks: {', '.join(available_tasks()) or 'none'})")


def load_task(name: str) -> Task:
    """Load and validate ``envs/<name>/task.yaml`` and its MJCF model. ``name`` is the name of the task's folder
    (``envs_dir()``): a path (``../envs/box_push``), or a name the file system cannot hold, is an unknown task."""
    if not isinstance(name, str):
        raise TypeError(f"a task name is a string, got {type(name).__name__} {name!r}")
    if name in ("", ".", "..") or Path(name).name != name or "\0" in name:  # the same task under another name
        raise _unknown_task(name, f"a task is named by its folder in {envs_dir()}, not by a path")
    folder = envs_dir() / name
    yaml_path = folder / "task.yaml"
    try:
        exists, is_file = yaml_path.exists(), yaml_path.is_file()
    except OSError as err:  # a name too long for the file system was exit 1, "File name too long"
        raise _unknown_task(name, f"no folder of that name can exist in {envs_dir()} ({err.strerror})") from err
    if exists and not is_file:  # was "unknown task: no .../task.yaml", which is there
        raise ConfigError(str(yaml_path), "", "is a directory (or other non-file), not the task's YAML file")
    if not is_file:
        raise _unknown_task(name, f"no {yaml_path}")
    source = str(yaml_path)
    mapping = read_yaml_mapping(yaml_path)
    spec = parse(TaskSpec, mapping, source)
    model_path = folder / spec.model
    if not model_path.is_file():
        problem = "is not a file (a directory?)" if model_path.exists() else "does not exist"
        raise ConfigError(source, "model", f"MJCF file {model_path} {problem}")
    try:
        mj_model = mujoco.MjModel.from_xml_path(str(model_path))
    except ValueError as err:
        raise ConfigError(str(model_path), "", f"malformed MJCF: {err}") from err
    check_model_finite(mj_model, f"{model_path} (with its includes)")
    check_timestep(mj_model, f"{model_path} (with its includes)")
    return _build_task(name, folder, spec, mj_model, source, task_digest(mapping, model_path))


def _build_task(name: str, folder: Path, spec: TaskSpec, m: mujoco.MjModel, source: str, digest: str) -> Task:
    layout = JointLayout.from_model(m)
    for group, what in (("robot_joints", "an actuated robot joint to plan with"), ("object_joints", "an object joint")):
        if not getattr(spec, group):  # was numpy's "need at least one array to concatenate"
            raise ConfigError(source, group, f"is empty: a task needs at least one, {what}")
    joint_ids = {}
    for group in ("robot_joints", "object_joints"):
        for i, jname in enumerate(getattr(spec, group)):
            jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, jname)
            if jid < 0:
                raise ConfigError(source, f"{group}[{i}]", f"no joint named {jname!r} in the model")
            if jid in joint_ids:
                raise ConfigError(source, f"{group}[{i}]", f"joint {jname!r} is listed twice")
            joint_ids[jid] = group
    unlisted = [m.joint(j).name for j in range(m.njnt) if j not in joint_ids]
    if unlisted:
        raise ConfigError(source, "object_joints", f"joints {unlisted} are neither robot nor object joints")

    robot_ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in spec.robot_joints]
    object_ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in spec.object_joints]
    actuators = []
    for i, jid in enumerate(robot_ids):
        key = f"robot_joints[{i}]"
        if int(m.jnt_type[jid]) not in (int(mujoco.mjtJoint.mjJNT_SLIDE), int(mujoco.mjtJoint.mjJNT_HINGE)):
            raise ConfigError(source, key, "robot joints must be slide or hinge joints")
        found = [
            a
            for a in range(m.nu)
            if int(m.actuator_trntype[a]) == int(mujoco.mjtTrn.mjTRN_JOINT) and m.actuator_trnid[a, 0] == jid
        ]
        if len(found) != 1:
            raise ConfigError(source, key, f"joint {spec.robot_joints[i]!r} needs exactly one actuator")
        a = found[0]
        if not m.actuator_ctrllimited[a]:
            raise ConfigError(source, key, f"actuator {m.actuator(a).name!r} must set ctrlrange")
        check_position_servo(m, a, source, key)
        actuators.append(a)
    if m.nu != len(actuators):
        raise ConfigError(source, "robot_joints", f"model has {m.nu} actuators, task lists {len(actuators)}")

    robot_dofs = np.concatenate([layout.dofs_of(j) for j in robot_ids])
    object_qpos = np.concatenate([layout.qpos_of(j) for j in object_ids])
    object_dofs = np.concatenate([layout.dofs_of(j) for j in object_ids])

    def vector(values: list[float], length: int, key: str) -> torch.Tensor:
        if len(values) != length:
            raise ConfigError(source, key, f"expected {length} values, got {len(values)}")
        tensor = torch.tensor(values, dtype=torch.float32)
        if not tensor.isfinite().all():
            raise ConfigError(source, key, f"values must be finite in float32 (|x| < {torch.finfo().max:.3g})")
        return tensor

    nu, nq, nv = len(actuators), m.nq, m.nv
    weights = torch.zeros(2 * nv)
    dw = spec.distance_weights
    nr, no = robot_dofs.size, object_dofs.size
    weights[torch.from_numpy(robot_dofs)] = vector(dw.robot_position, nr, "distance_weights.robot_position")
    weights[nv + torch.from_numpy(robot_dofs)] = vector(dw.robot_velocity, nr, "distance_weights.robot_velocity")
    weights[torch.from_numpy(object_dofs)] = vector(dw.object_position, no, "distance_weights.object_position")
    weights[nv + torch.from_numpy(object_dofs)] = vector(dw.object_velocity, no, "distance_weights.object_velocity")
    if not (weights > 0).any():
        raise ConfigError(
            source, "distance_weights", "all weights are zero: every state would be at distance 0 from the goal"
        )

    sites = []
    movers = {"robot_site": (set(robot_ids), "robot"), "object_site": (set(object_ids), "object")}
    for i, sensor in enumerate(spec.proximity.sensors):
        pair = []
        for role in ("robot_site", "object_site"):
            sname, key = getattr(sensor, role), f"proximity.sensors[{i}].{role}"
            sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, sname)
            if sid < 0:
                raise ConfigError(source, key, f"no site named {sname!r} in the model")
            joints, group = movers[role]
            if not joints & site_joints(m, sid):  # a distance to a fixed point, or from the object to itself
                raise ConfigError(source, key, f"site {sname!r} moves with none of the {group} joints")
            pair.append(sid)
        sites.append(pair)

    act = spec.action
    ratio = act.time_step / (m.opt.timestep * act.control_substeps)
    if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
        raise ConfigError(
            source,
            "action.time_step",
            f"{act.time_step} s is not a whole multiple of timestep {m.opt.timestep} x control_substeps "
            f"{act.control_substeps}",
        )
    magnitude = vector(act.magnitude, nu, "action.magnitude")
    if len(spec.planner.action_distribution) != 4:
        raise ConfigError(source, "planner.action_distribution", "expected 4 non-negative weights")
    if sum(spec.planner.action_distribution) <= 0:
        raise ConfigError(source, "planner.action_distribution", "weights must not all be zero")

    bounds = spec.state_bounds
    qpos_lower = vector(bounds.qpos_lower, nq, "state_bounds.qpos_lower")
    qpos_upper = vector(bounds.qpos_upper, nq, "state_bounds.qpos_upper")
    qvel_lower = vector(bounds.qvel_lower, nv, "state_bounds.qvel_lower")
    qvel_upper = vector(bounds.qvel_upper, nv, "state_bounds.qvel_upper")
    if (qpos_lower > qpos_upper).any() or (qvel_lower > qvel_upper).any():
        raise ConfigError(source, "state_bounds", "a lower bound exceeds its upper bound")

    start_qpos, start_qvel = vector(spec.start.qpos, nq, "start.qpos"), vector(spec.start.qvel, nv, "start.qvel")
    goal_qpos, goal_qvel = vector(spec.goal.qpos, nq, "goal.qpos"), vector(spec.goal.qvel, nv, "goal.qvel")
    sanity = spec.sanity
    for key, state in (("start", spec.start), ("goal", spec.goal)):
        check_state(m, state.qpos, state.qvel, key, source, sanity.max_abs_qpos, sanity.max_abs_qvel)
    check_inside(spec.goal.qpos, bounds.qpos_lower, bounds.qpos_upper, "goal.qpos", "state_bounds.qpos", source)
    check_inside(spec.goal.qvel, bounds.qvel_lower, bounds.qvel_upper, "goal.qvel", "state_bounds.qvel", source)
    boxes: dict[str, tuple[torch.Tensor, torch.Tensor]] = {}
    for key, dist, nominal in (
        ("goal", spec.goal_distribution, spec.goal),
        ("start", spec.start_distribution, spec.start),
    ):
        if dist is not None:
            box = f"{key}_distribution"
            boxes[key] = (
                vector(dist.qpos_lower, nq, f"{box}.qpos_lower"),
                vector(dist.qpos_upper, nq, f"{box}.qpos_upper"),
            )
            check_qpos_box(m, dist.qpos_lower, dist.qpos_upper, box, source, sanity.max_abs_qpos)
            check_inside(nominal.qpos, dist.qpos_lower, dist.qpos_upper, f"{key}.qpos", box, source)
    goal_lower, goal_upper = boxes.get("goal", (None, None))
    start_lower, start_upper = boxes.get("start", (None, None))
    ctrl = m.actuator_ctrlrange[actuators]
    robot_adr = [int(layout.qpos_of(j)[0]) for j in robot_ids]
    starts = {"start.qpos": spec.start.qpos}
    if spec.start_distribution is not None:  # every start it draws: its corners' robot joints
        dist = spec.start_distribution
        starts |= {"start_distribution.qpos_lower": dist.qpos_lower, "start_distribution.qpos_upper": dist.qpos_upper}
    for key, qpos in starts.items():
        robot = [qpos[adr] for adr in robot_adr]
        check_inside(robot, ctrl[:, 0].tolist(), ctrl[:, 1].tolist(), f"{key} (robot joint)", "ctrlrange", source)
    offset = state_difference(layout, start_qpos, start_qvel, goal_qpos, goal_qvel)
    start_distance = float((weights * offset.square()).sum())
    if not start_distance > 0:
        raise ConfigError(source, "goal", "the start already is the goal under distance_weights (distance 0)")
    if not math.isfinite(start_distance):
        raise ConfigError(source, "distance_weights", "d(start, goal)^2 overflows float32: the weights are too large")
    if goal_lower is not None or start_lower is not None:
        # the nearest start and goal of their boxes (per coordinate, for diagonal weights) must not coincide
        s_low, s_high = (start_qpos, start_qpos) if start_lower is None else (start_lower, start_upper)
        g_low, g_high = (goal_qpos, goal_qpos) if goal_lower is None else (goal_lower, goal_upper)
        start_near = torch.minimum(torch.maximum(g_low, s_low), s_high)
        goal_near = torch.minimum(torch.maximum(start_near, g_low), g_high)
        nearest_offset = state_difference(layout, start_near, start_qvel, goal_near, goal_qvel)
        if not float((weights * nearest_offset.square()).sum()) > 0:
            if start_lower is None:
                raise ConfigError(
                    source, "goal_distribution", "contains the start under distance_weights (a goal at distance 0)"
                )
            goals = "goal_distribution" if goal_lower is not None else "the goal"
            raise ConfigError(
                source, "start_distribution", f"holds a start at distance 0 from {goals} under distance_weights"
            )

    object_lower = object_upper = None
    if spec.object_bounds is not None:
        n_obj = len(object_qpos)
        object_lower = vector(spec.object_bounds.qpos_lower, n_obj, "object_bounds.qpos_lower")
        object_upper = vector(spec.object_bounds.qpos_upper, n_obj, "object_bounds.qpos_upper")
        low, high = spec.object_bounds.qpos_lower, spec.object_bounds.qpos_upper
        for i, (a, b) in enumerate(zip(low, high, strict=True)):
            if a > b:
                raise ConfigError(source, f"object_bounds.qpos_lower[{i}]", f"{a:g} exceeds qpos_upper[{i}] = {b:g}")
        held = {"start.qpos": spec.start.qpos, "goal.qpos": spec.goal.qpos}
        boxes_of = (("start_distribution", spec.start_distribution), ("goal_distribution", spec.goal_distribution))
        for key, dist in boxes_of:
            if dist is not None:
                held |= {f"{key}.qpos_lower": dist.qpos_lower, f"{key}.qpos_upper": dist.qpos_upper}
        for key, qpos in held.items():
            values = [qpos[int(adr)] for adr in object_qpos]
            check_inside(values, low, high, f"{key} (object joint)", "object_bounds", source)

    ctrl_range = torch.tensor(m.actuator_ctrlrange[actuators], dtype=torch.float32).reshape(nu, 2)
    return Task(
        name=name,
        folder=folder,
        spec=spec,
        mj_model=m,
        layout=layout,
        robot_qpos=torch.tensor([layout.qpos_of(j)[0] for j in robot_ids], dtype=torch.long),
        robot_dofs=torch.from_numpy(robot_dofs).long(),
        object_qpos=torch.from_numpy(object_qpos).long(),
        object_dofs=torch.from_numpy(object_dofs).long(),
        actuators=torch.tensor(actuators, dtype=torch.long),
        ctrl_lower=ctrl_range[:, 0].contiguous(),
        ctrl_upper=ctrl_range[:, 1].contiguous(),
        action_magnitude=magnitude,
        distance_weights=weights,
        sensor_sites=torch.tensor(sites, dtype=torch.long).reshape(-1, 2),
        start_qpos=start_qpos,
        start_qvel=start_qvel,
        goal_qpos=goal_qpos,
        goal_qvel=goal_qvel,
        qpos_lower=qpos_lower,
        qpos_upper=qpos_upper,
        qvel_lower=qvel_lower,
        qvel_upper=qvel_upper,
        goal_lower=goal_lower,
        goal_upper=goal_upper,
        start_lower=start_lower,
        start_upper=start_upper,
        object_lower=object_lower,
        object_upper=object_upper,
        digest=digest,
    )
