"""The last check of every outgoing command, right before it is sent: every value finite, positions inside
the joint limits and within the rate limit of the previous command, gains between zero and full, the
velocity safety limit and the end time as configured. A command that fails is not sent: the loop stops."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from jacta_rl.deploy.deployment import Deployment
from jacta_rl.deploy.errors import UnsafeCommand
from jacta_rl.deploy.settings import Safety

POSITION_TOLERANCE = 1e-6
"""rad: room for the float32 wire format's rounding (2.4e-7 rad at |q| = 2π) in the limit checks."""
GAIN_TOLERANCE = 1e-6
"""Relative room for the float32 rounding of gains."""


def command_range(dep: Deployment, joints: np.ndarray, start: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """([n], [n]) allowed positions of policy joints ``joints`` for a run that began at pose ``start`` [n]:
    the deployment's command range, widened to ``start`` where the robot began outside it (the schedule
    then moves it inwards at the rate limit, never further out)."""
    return np.minimum(dep.lower[joints], start), np.maximum(dep.upper[joints], start)


class CommandGuard:
    """Checks the commands of one robot's stream, each against the previous one.

    Args:
        names: [n] joint names, in message order (for the error message).
        lower, upper: [n] allowed positions, rad.
        max_speed: [n] largest change of position per second, rad/s (0: a held joint).
        full_kp, full_kd: [n] full gains; a message's gains lie in [0, full].
        start: [n] measured pose the first command is rate-limited from, rad.
        safety: the ``velocity_limit`` and ``command_horizon_s`` every message must carry.
    """

    def __init__(
        self,
        names: Sequence[str],
        lower: np.ndarray,
        upper: np.ndarray,
        max_speed: np.ndarray,
        full_kp: np.ndarray,
        full_kd: np.ndarray,
        start: np.ndarray,
        safety: Safety,
    ):
        self.names, self.lower, self.upper, self.max_speed = list(names), lower, upper, max_speed
        self.full_kp, self.full_kd, self.safety = full_kp, full_kd, safety
        self.previous = np.asarray(start, dtype=np.float64).copy()
        self.checked = 0
        """Commands that passed."""

    def _fail(self, what: str, values: np.ndarray, bad: np.ndarray) -> None:
        i = int(np.flatnonzero(bad)[0])
        raise UnsafeCommand(f"{self.names[i]} {what} {values[i]:.6g}")

    def _finite(self, what: str, values: np.ndarray) -> None:
        if not np.isfinite(values).all():
            self._fail(f"{what} not finite:", values, ~np.isfinite(values))

    def check(
        self,
        positions: np.ndarray,
        dt: float,
        *,
        kp: np.ndarray | None = None,
        kd: np.ndarray | None = None,
        load: np.ndarray | None = None,
        velocity: np.ndarray | None = None,
        velocity_limit: float | None = None,
        ahead_s: float | None = None,
    ) -> None:
        """Raise ``UnsafeCommand`` unless the command is safe to send; then it becomes the previous command.

        ``positions`` [n] rad reached ``dt`` s after the previous command; the optional parts are checked
        where the message carries them: gains [n], feed-forward load [n] N·m, velocity [n] rad/s, the
        velocity safety limit rad/s and how far ahead its end time lies, s.
        """
        positions = np.asarray(positions, dtype=np.float64)
        self._finite("position", positions)
        tol = POSITION_TOLERANCE
        bad = (positions < self.lower - tol) | (positions > self.upper + tol)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise UnsafeCommand(
                f"{self.names[i]} position {positions[i]:.6g} outside its limits "
                f"[{self.lower[i]:.6g}, {self.upper[i]:.6g}]"
            )
        step = np.abs(positions - self.previous)
        allowed = self.max_speed * dt + tol
        if (step > allowed).any():
            i = int(np.flatnonzero(step > allowed)[0])
            raise UnsafeCommand(
                f"{self.names[i]} moves {step[i]:.6g} rad in {dt:.6g} s, beyond the rate limit "
                f"{self.max_speed[i]:g} rad/s"
            )
        for what, gains, full in (("k_q_p", kp, self.full_kp), ("k_qd_p", kd, self.full_kd)):
            if gains is None:
                continue
            gains = np.asarray(gains, dtype=np.float64)
            self._finite(what, gains)
            bad = (gains < 0.0) | (gains > full * (1.0 + GAIN_TOLERANCE))
            if bad.any():
                self._fail(f"{what} outside [0, full gain]:", gains, bad)
        for what, values in (("load", load), ("velocity", velocity)):
            if values is not None:
                self._finite(what, np.asarray(values, dtype=np.float64))
        if velocity is not None:
            velocity = np.asarray(velocity, dtype=np.float64)
            if (np.abs(velocity) > self.safety.velocity_limit).any():
                self._fail("velocity beyond --velocity-limit:", velocity, np.abs(velocity) > self.safety.velocity_limit)
        if velocity_limit is not None and not np.isclose(velocity_limit, self.safety.velocity_limit, rtol=1e-6):
            raise UnsafeCommand(f"velocity safety limit {velocity_limit!r} is not --velocity-limit")
        if ahead_s is not None and not 0.0 < ahead_s <= self.safety.command_horizon_s + 1e-3:
            raise UnsafeCommand(f"end time {ahead_s!r} s ahead, not within --command-horizon-s")
        self.previous = positions
        self.checked += 1
