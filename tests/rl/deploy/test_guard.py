"""The last check of an outgoing command (jacta_rl.deploy.guard) on its own."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from jacta_rl.deploy.errors import UnsafeCommand
from jacta_rl.deploy.guard import CommandGuard, command_range
from jacta_rl.deploy.settings import Safety

SAFETY = Safety(max_joint_speed=1.0, velocity_limit=3.0, command_horizon_s=0.1)
RATE = 100.0


def guard(start=(0.0, 0.5)) -> CommandGuard:
    """Joint a in [-1, 1] driven at 1 rad/s with full gains (10, 1); joint b held at 0.5 with gains (5, 0.5)."""
    lower, upper = np.array([-1.0, 0.5]), np.array([1.0, 0.5])
    speed, kp, kd = np.array([1.0, 0.0]), np.array([10.0, 5.0]), np.array([1.0, 0.5])
    return CommandGuard(["a", "b"], lower, upper, speed, kp, kd, np.array(start), SAFETY)


def test_a_safe_stream_passes_and_advances():
    g = guard()
    for k in range(1, 50):
        g.check(np.array([0.01 * k, 0.5]), 1 / RATE, kp=np.array([10.0, 5.0]), kd=np.array([1.0, 0.5]),
                load=np.zeros(2), velocity=np.zeros(2), velocity_limit=3.0, ahead_s=0.1)  # fmt: skip
    assert g.checked == 49 and g.previous[0] == pytest.approx(0.49)


@pytest.mark.parametrize(
    ("positions", "extra", "message"),
    [
        ([np.nan, 0.5], {}, "a position not finite: nan"),
        ([0.0, np.inf], {}, "b position not finite: inf"),
        ([0.005, 0.6], {}, "b position 0.6 outside its limits [0.5, 0.5]"),
        ([0.02, 0.5], {}, "a moves 0.02 rad in 0.01 s, beyond the rate limit 1 rad/s"),
        ([0.0, 0.5], {"kp": np.array([10.1, 5.0])}, "a k_q_p outside [0, full gain]: 10.1"),
        ([0.0, 0.5], {"kd": np.array([1.0, -0.1])}, "b k_qd_p outside [0, full gain]: -0.1"),
        ([0.0, 0.5], {"load": np.array([0.0, np.nan])}, "b load not finite"),
        ([0.0, 0.5], {"velocity": np.array([4.0, 0.0])}, "a velocity beyond --velocity-limit"),
        ([0.0, 0.5], {"velocity_limit": float("nan")}, "velocity safety limit nan is not --velocity-limit"),
        ([0.0, 0.5], {"ahead_s": 0.5}, "end time 0.5 s ahead, not within --command-horizon-s"),
        ([0.0, 0.5], {"ahead_s": -0.01}, "end time -0.01 s ahead"),
    ],
)
def test_each_check_trips_and_names_the_joint(positions, extra, message):
    g = guard()
    with pytest.raises(UnsafeCommand, match=message.replace("[", r"\[").replace("]", r"\]")):
        g.check(np.array(positions), 1 / RATE, **extra)
    assert g.checked == 0 and (g.previous == [0.0, 0.5]).all()  # a refused command is not the previous one


def test_float32_rounding_of_the_wire_format_is_not_a_violation():
    g = guard()
    step = np.float32(0.01)  # 0.0099999998: a full-speed step as the message carries it
    g.check(np.array([float(np.float32(0.0) + step), 0.5]), 1 / RATE)
    g.check(np.array([float(np.float32(1.0)), 0.5]), 1.0)  # at the limit


def test_a_robot_that_starts_outside_may_only_come_back():
    """The allowed range is widened to the activation pose: a start at 1.2 (beyond the upper limit 1) may
    be commanded inwards, never further out."""
    dep = SimpleNamespace(lower=np.array([-1.0, -1.0]), upper=np.array([1.0, 1.0]))
    lower, upper = command_range(dep, np.array([1]), np.array([1.2]))
    assert lower.tolist() == [-1.0] and upper.tolist() == [1.2]
    g = CommandGuard(["a"], lower, upper, np.array([1.0]), np.ones(1), np.ones(1), np.array([1.2]), SAFETY)
    g.check(np.array([1.19]), 1 / RATE)
    with pytest.raises(UnsafeCommand, match="outside its limits"):
        g.check(np.array([1.2 + 1e-3]), 1 / RATE)
