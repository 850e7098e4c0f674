"""Checks of a task's start and goal and of its compiled MJCF model that the YAML schema cannot make.

``load_task`` runs them after the schema (types, finiteness, declared ranges) has passed; each raises a
``ConfigError`` naming the file and key, or the MJCF element, and what to change.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from jacta_warp.config import ConfigError

_QUAT_TOLERANCE = 1e-3
"""A start or goal quaternion may differ from unit norm by this much (rounded decimals in a YAML file)."""
_LIMIT_TOLERANCE = 1e-9
"""Slack on joint and command ranges (float64 rounding of the compiled model)."""

_ELEMENTS = {
    "body": mujoco.mjtObj.mjOBJ_BODY,
    "jnt": mujoco.mjtObj.mjOBJ_JOINT,
    "geom": mujoco.mjtObj.mjOBJ_GEOM,
    "site": mujoco.mjtObj.mjOBJ_SITE,
    "cam": mujoco.mjtObj.mjOBJ_CAMERA,
    "light": mujoco.mjtObj.mjOBJ_LIGHT,
    "mesh": mujoco.mjtObj.mjOBJ_MESH,
    "hfield": mujoco.mjtObj.mjOBJ_HFIELD,
    "tex": mujoco.mjtObj.mjOBJ_TEXTURE,
    "mat": mujoco.mjtObj.mjOBJ_MATERIAL,
    "pair": mujoco.mjtObj.mjOBJ_PAIR,
    "eq": mujoco.mjtObj.mjOBJ_EQUALITY,
    "tendon": mujoco.mjtObj.mjOBJ_TENDON,
    "actuator": mujoco.mjtObj.mjOBJ_ACTUATOR,
    "sensor": mujoco.mjtObj.mjOBJ_SENSOR,
    "key": mujoco.mjtObj.mjOBJ_KEY,
}
"""Field-name prefix of ``MjModel`` arrays -> the MJCF element type their rows describe."""


def check_model_finite(m: mujoco.MjModel, source: str) -> None:
    """Every floating-point number of the compiled model (and of ``m.opt``) is finite; MuJoCo itself only
    warns about a NaN in the XML and compiles an inf, which would make every world invalid or wrong."""
    for name in sorted(dir(m.opt)):
        value = getattr(m.opt, name, None)
        if isinstance(value, float | np.ndarray) and not np.isfinite(value).all():
            raise ConfigError(source, f"<option {name}>", f"is not finite ({value}): fix the MJCF")
    for name in sorted(dir(m)):
        if name.startswith("_"):
            continue
        try:
            value = getattr(m, name)
        except Exception:  # a property that is no array may raise on some builds
            continue
        if not isinstance(value, np.ndarray) or value.dtype.kind != "f" or np.isfinite(value).all():
            continue
        row = int(np.argwhere(~np.isfinite(value))[0][0]) if value.ndim else 0
        raise ConfigError(source, _element(m, name, row), f"{name} is not finite ({value[row]}): fix the MJCF")


def check_timestep(m: mujoco.MjModel, source: str) -> None:
    """The physics step is positive: MuJoCo compiles ``timestep="0"`` (and a negative one), which divided by
    zero in the action-step check or was reported as "not a whole multiple of timestep -0.01"."""
    if not m.opt.timestep > 0:
        raise ConfigError(source, "<option timestep>", f"must be > 0 s, got {m.opt.timestep:g}: fix the MJCF")


_SERVO_DYNAMICS = (int(mujoco.mjtDyn.mjDYN_NONE), int(mujoco.mjtDyn.mjDYN_FILTER), int(mujoco.mjtDyn.mjDYN_FILTEREXACT))
"""Dynamics under which the control stays a position reference (``<position>``, with ``timeconst`` a filter)."""


def check_position_servo(m: mujoco.MjModel, actuator: int, source: str, key: str) -> None:
    """Actuator ``actuator`` is a position servo of its joint, force = kp (ctrl - q) - kv q̇ with kp > 0, kv >= 0 and
    gear 1, as ``<position kp=.. kv=..>`` compiles: the simulators send it the position reference in joint units.
    A ``<motor>`` (ctrl a torque), a ``<velocity>`` (a speed), ``kp="0"`` or a gear (tracking q = ctrl / gear)
    loaded and silently planned with the reference as whatever its control means."""
    name = m.actuator(actuator).name or f"#{actuator}"
    kp, bias = float(m.actuator_gainprm[actuator, 0]), m.actuator_biasprm[actuator, :3]
    problems = []
    if int(m.actuator_gaintype[actuator]) != int(mujoco.mjtGain.mjGAIN_FIXED) or not kp > 0:
        problems.append(f"its gain is not a fixed kp > 0 (kp {kp:g})")
    if int(m.actuator_biastype[actuator]) != int(mujoco.mjtBias.mjBIAS_AFFINE) or bias[0] != 0 or bias[1] != -kp:
        problems.append(f"its bias is not -kp q (biasprm {bias[0]:g} {bias[1]:g} {bias[2]:g})")
    elif bias[2] > 0:
        problems.append(f"its velocity gain kv = {-bias[2]:g} is negative")
    if int(m.actuator_dyntype[actuator]) not in _SERVO_DYNAMICS:
        problems.append(f"its dynamics {mujoco.mjtDyn(int(m.actuator_dyntype[actuator])).name} are not a filter")
    if float(m.actuator_gear[actuator, 0]) != 1.0:
        problems.append(f"its gear is {float(m.actuator_gear[actuator, 0]):g}, not 1")
    if problems:
        raise ConfigError(
            source,
            key,
            f"actuator {name!r} is not a position servo of its joint ({'; '.join(problems)}): use "
            '<position joint=".." kp=".." kv=".."> (the action is a joint position reference)',
        )


def _element(m: mujoco.MjModel, field: str, row: int) -> str:
    """'joint 'x'' for row ``row`` of model array ``field`` (the dof's joint for ``dof_*``), else the row."""
    prefix = field.split("_", 1)[0]
    if prefix == "dof":
        prefix, row = "jnt", int(m.dof_jntid[row])
    kind = _ELEMENTS.get(prefix)
    if kind is None:
        return f"{field}[{row}]"
    name = mujoco.mj_id2name(m, kind, row) or f"#{row}"
    return f"{kind.name.removeprefix('mjOBJ_').lower()} {name!r}"


def check_state(
    m: mujoco.MjModel,
    qpos: list[float],
    qvel: list[float],
    key: str,
    source: str,
    max_abs_qpos: float,
    max_abs_qvel: float,
) -> None:
    """The state ``key`` (``start`` or ``goal``) lies inside the ranges of limited slide and hinge joints,
    inside the sanity bounds (a world beyond them is flagged invalid), and has unit quaternions."""
    for j in range(m.njnt):
        kind, adr = int(m.jnt_type[j]), int(m.jnt_qposadr[j])
        name = m.joint(j).name
        if kind in (int(mujoco.mjtJoint.mjJNT_SLIDE), int(mujoco.mjtJoint.mjJNT_HINGE)) and m.jnt_limited[j]:
            low, high = (float(x) for x in m.jnt_range[j])
            if not low - _LIMIT_TOLERANCE <= qpos[adr] <= high + _LIMIT_TOLERANCE:
                message = f"{qpos[adr]:g} lies outside the range [{low:g}, {high:g}] of joint {name!r}"
                raise ConfigError(source, f"{key}.qpos[{adr}]", message)
        quat = {int(mujoco.mjtJoint.mjJNT_FREE): adr + 3, int(mujoco.mjtJoint.mjJNT_BALL): adr}.get(kind)
        if quat is not None:
            norm = math.sqrt(sum(q * q for q in qpos[quat : quat + 4]))
            if abs(norm - 1.0) > _QUAT_TOLERANCE:
                raise ConfigError(
                    source,
                    f"{key}.qpos[{quat}:{quat + 4}]",
                    f"quaternion of joint {name!r} has norm {norm:g}, expected a unit quaternion (w, x, y, z)",
                )
        if kind == int(mujoco.mjtJoint.mjJNT_BALL) and m.jnt_limited[j]:
            q = qpos[adr : adr + 4]
            angle, limit = max_turn(q, q), float(max(m.jnt_range[j]))
            if angle > limit + _LIMIT_TOLERANCE:
                message = f"joint {name!r} turns {angle:.3g} rad, beyond its range {limit:.3g} rad"
                raise ConfigError(source, f"{key}.qpos[{adr}:{adr + 4}]", message)
    for vector, bound, part in ((qpos, max_abs_qpos, "qpos"), (qvel, max_abs_qvel, "qvel")):
        for i, value in enumerate(vector):
            if abs(value) > bound:
                message = f"|{value:g}| exceeds sanity.max_abs_{part} = {bound:g}: every world would be invalid"
                raise ConfigError(source, f"{key}.{part}[{i}]", message)


def check_inside(values: list[float], lower: list[float], upper: list[float], key: str, box: str, source: str) -> None:
    """Every ``values[i]`` lies in [lower[i], upper[i]] (the box named ``box``)."""
    for i, (value, low, high) in enumerate(zip(values, lower, upper, strict=True)):
        if not low <= value <= high:
            raise ConfigError(source, f"{key}[{i}]", f"{value:g} lies outside {box} [{low:g}, {high:g}]")


def check_qpos_box(
    m: mujoco.MjModel, lower: list[float], upper: list[float], key: str, source: str, max_abs_qpos: float
) -> None:
    """A box of joint positions (``key``: ``goal_distribution`` or ``start_distribution``): lower <= upper,
    inside the ranges of limited slide and hinge joints and inside the sanity bound on qpos, and turning no
    limited ball joint beyond its range (quaternions are drawn per component, then normalised)."""
    for i, (low, high) in enumerate(zip(lower, upper, strict=True)):
        if low > high:
            raise ConfigError(source, f"{key}.qpos_lower[{i}]", f"{low:g} exceeds qpos_upper[{i}] = {high:g}")
        for side, value in (("qpos_lower", low), ("qpos_upper", high)):
            if abs(value) > max_abs_qpos:
                message = f"|{value:g}| exceeds sanity.max_abs_qpos = {max_abs_qpos:g}: such states are invalid"
                raise ConfigError(source, f"{key}.{side}[{i}]", message)
    for j, adr, low, high in limited_joint_ranges(m):
        for side, value in (("qpos_lower", lower[adr]), ("qpos_upper", upper[adr])):
            if not low - _LIMIT_TOLERANCE <= value <= high + _LIMIT_TOLERANCE:
                message = f"{value:g} lies outside the range [{low:g}, {high:g}] of joint {m.joint(j).name!r}"
                raise ConfigError(source, f"{key}.{side}[{adr}]", message)
    for j in range(m.njnt):  # a limited ball joint: the largest turn of the box's (normalised) quaternions
        if int(m.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_BALL) and m.jnt_limited[j]:
            adr = int(m.jnt_qposadr[j])
            angle, limit = max_turn(lower[adr : adr + 4], upper[adr : adr + 4]), float(max(m.jnt_range[j]))
            if angle > limit + _LIMIT_TOLERANCE:
                message = f"joint {m.joint(j).name!r} turns up to {angle:.3g} rad, beyond its range {limit:.3g} rad"
                raise ConfigError(source, f"{key}.qpos_lower/qpos_upper[{adr}:{adr + 4}]", message)


def max_turn(lower: list[float], upper: list[float]) -> float:
    """The largest rotation angle (rad, in [0, pi]) of the normalised quaternions (w, x, y, z) of the box
    [lower, upper]: 2 atan2(|v|, |w|) is largest at the largest |v| and the smallest |w|, which the box's
    components reach independently (MuJoCo limits a ball joint's angle so, q and -q alike; a zero draw
    becomes the identity, angle 0)."""
    v = math.sqrt(sum(max(a * a, b * b) for a, b in zip(lower[1:], upper[1:], strict=True)))
    w = 0.0 if lower[0] <= 0.0 <= upper[0] else min(abs(lower[0]), abs(upper[0]))
    return 2.0 * math.atan2(v, w)


def limited_joint_ranges(m: mujoco.MjModel) -> list[tuple[int, int, float, float]]:
    """(joint id, qpos address, lower, upper) of every limited slide or hinge joint (m or rad)."""
    kinds = (int(mujoco.mjtJoint.mjJNT_SLIDE), int(mujoco.mjtJoint.mjJNT_HINGE))
    return [
        (j, int(m.jnt_qposadr[j]), float(m.jnt_range[j, 0]), float(m.jnt_range[j, 1]))
        for j in range(m.njnt)
        if int(m.jnt_type[j]) in kinds and m.jnt_limited[j]
    ]
