"""The deployment's safety settings and the ranges every one of them must lie in before the tool connects."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from jacta_rl.deploy.errors import DeployError

MAX_RATE_HZ = 333.0
"""Fastest command stream: the top of the 100-333 Hz the joint-control API documents (and its state stream's rate)."""
MAX_VELOCITY_LIMIT = 10.0
"""Highest ``velocity_safety_limit`` accepted, rad/s: above it the robot's own velocity fault is no safety net."""
MAX_HORIZON_S = 1.0
"""Longest ``command_horizon_s``: a client that stalls keeps the robot on its last reference at most this long."""
MAX_TIMEOUT_S = 1.0
"""Longest state, object pose and E-stop staleness the watchdog accepts, s."""
MAX_GAIN_RAMP_S = 60.0
MAX_LIMIT_MARGIN = 0.5
"""Largest margin inside the joint ranges, rad."""


@dataclass(frozen=True, kw_only=True)
class Safety:
    """The safety settings of a deployment (the command's numeric flags of the same names); the command
    checks them with ``check_safety`` before it loads or connects anything."""

    max_joint_speed: float = 1.0
    """Largest commanded position change per second, rad/s (each message moves at most this / rate)."""
    velocity_limit: float = 3.0
    """``velocity_safety_limit`` sent in every update, rad/s: beyond it the robot faults itself."""
    gain_ramp_s: float = 1.0
    """Gains rise linearly from 0 to full over this time after activation, s (rounded up to whole ticks)."""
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


def _flag(name: str) -> str:
    return f"--{name.replace('_', '-')}"


def safety_problems(safety: Safety, rate_hz: float) -> list[str]:
    """What is wrong with the settings, one entry per setting (empty: all finite and in range).

    The ranges: ``0 < rate_hz <= 333``; ``0 < velocity_limit <= 10``; ``0 < max_joint_speed <=
    velocity_limit``; ``0 < move_speed <= max_joint_speed``; ``1 / rate_hz <= gain_ramp_s <= 60`` and
    ``1 / rate_hz <= command_horizon_s <= 1`` (at least one tick, so no message expires before the
    next is due); ``0 < state_timeout_s, object_timeout_s, estop_poll_s <= 1``; ``0 <= limit_margin <= 0.5``.
    """
    named = {"rate_hz": rate_hz} | {f.name: getattr(safety, f.name) for f in dataclasses.fields(Safety)}
    problems = [f"{_flag(n)} {v} is not a finite number" for n, v in named.items() if not math.isfinite(v)]
    if problems:
        return problems
    s = safety
    ranges = (
        ("rate_hz", rate_hz, 0.0, MAX_RATE_HZ, "Hz"),
        ("velocity_limit", s.velocity_limit, 0.0, MAX_VELOCITY_LIMIT, "rad/s"),
        ("max_joint_speed", s.max_joint_speed, 0.0, s.velocity_limit, "rad/s (at most --velocity-limit)"),
        ("move_speed", s.move_speed, 0.0, s.max_joint_speed, "rad/s (at most --max-joint-speed)"),
        ("state_timeout_s", s.state_timeout_s, 0.0, MAX_TIMEOUT_S, "s"),
        ("object_timeout_s", s.object_timeout_s, 0.0, MAX_TIMEOUT_S, "s"),
        ("estop_poll_s", s.estop_poll_s, 0.0, MAX_TIMEOUT_S, "s"),
    )
    for name, value, low, high, unit in ranges:
        if not low < value <= high:
            problems.append(f"{_flag(name)} {value:g} is outside ({low:g}, {high:g}] {unit}")
    tick = 1.0 / rate_hz if 0.0 < rate_hz <= MAX_RATE_HZ else 1.0 / MAX_RATE_HZ
    for name, value, high in (
        ("gain_ramp_s", s.gain_ramp_s, MAX_GAIN_RAMP_S),
        ("command_horizon_s", s.command_horizon_s, MAX_HORIZON_S),
    ):
        if not tick <= value <= high:
            problems.append(f"{_flag(name)} {value:g} is outside [{tick:g}, {high:g}] s (from one tick at --rate-hz)")
    if not 0.0 <= s.limit_margin <= MAX_LIMIT_MARGIN:
        problems.append(f"{_flag('limit_margin')} {s.limit_margin:g} is outside [0, {MAX_LIMIT_MARGIN:g}] rad")
    return problems


def check_safety(safety: Safety, rate_hz: float) -> None:
    """Raise ``DeployError`` naming every setting that is non-finite or out of range (see ``safety_problems``)."""
    problems = safety_problems(safety, rate_hz)
    if problems:
        raise DeployError("unsafe settings: " + "; ".join(problems))
