"""The command schedule of one run: gain ramp, move to the start pose, the policy's first-order holds
(clamped to the joint ranges and rate-limited per message), then a short hold."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from jacta_rl.deploy.deployment import Deployment
from jacta_rl.deploy.errors import DeployError
from jacta_rl.deploy.settings import Safety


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
