"""The control loop on the MuJoCo twin: the watchdog's stops, and an unsafe command that is withheld."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
import torch

from jacta_rl.deploy import loop
from jacta_rl.deploy import twin as twin_module
from jacta_rl.deploy.deployment import prepare
from jacta_rl.deploy.errors import UnsafeCommand
from jacta_rl.deploy.loop import run
from jacta_rl.deploy.schedule import Schedule, Setpoint
from jacta_rl.deploy.settings import Safety
from jacta_rl.deploy.twin import Twin, TwinLink
from jacta_rl.policy import load_policy

SAFETY = Safety(gain_ramp_s=0.05)
BAD_TICK = 12


def dry_run(policy, monkeypatch: pytest.MonkeyPatch | None = None, corrupt=None, n_links: int = 1):
    """A two-action dry run; ``corrupt(setpoint, dep)`` replaces the setpoint of tick BAD_TICK."""
    dep = prepare(policy, None, SAFETY)
    if corrupt is not None:
        setpoint = Schedule.setpoint

        def corrupted(self, tick: int, with_load: bool = True) -> Setpoint:
            good = setpoint(self, tick, with_load)
            return corrupt(good, dep) if tick == BAD_TICK else good

        monkeypatch.setattr(Schedule, "setpoint", corrupted)
    schedule = Schedule(dep, 100.0, SAFETY, n_actions=2)
    twin = Twin(dep, 100.0)
    links = [TwinLink(twin, dep, SAFETY, 0) for _ in range(n_links)]
    return run(dep, schedule, links, twin, SAFETY, twin, twin_is_robot=True), schedule, links, dep


def test_watchdog_stops_on_non_finite_policy_output(run_dir: Path):
    policy = load_policy(run_dir)
    with torch.no_grad():
        policy.actor.mlp[-1].bias.fill_(float("nan"))
    summary, schedule, links, _ = dry_run(policy)
    assert summary["stop_reason"] == "non-finite policy output" and not summary["completed"]
    assert summary["ticks_sent"] == len(links[0].record) == schedule.policy_start  # the action's tick is not sent
    assert summary["actions"] == 0 and summary["success"] is False


def _nan_position(s: Setpoint, dep) -> Setpoint:
    return Setpoint(np.where(np.arange(dep.nu) == 1, np.nan, s.positions), s.gain_scale, s.load, s.phase)


def _beyond_limit(s: Setpoint, dep) -> Setpoint:
    return Setpoint(np.maximum(s.positions, dep.upper + 0.1), s.gain_scale, s.load, s.phase)


def _jump(s: Setpoint, dep) -> Setpoint:
    return Setpoint(s.positions + 0.05, s.gain_scale, s.load, s.phase)


def _nan_load(s: Setpoint, dep) -> Setpoint:
    return Setpoint(s.positions, s.gain_scale, np.full(dep.nu, np.nan), s.phase)


def _gain_above_full(s: Setpoint, dep) -> Setpoint:
    return Setpoint(s.positions, 1.5, s.load, s.phase)


@pytest.mark.parametrize(
    ("corrupt", "message"),
    [
        (_nan_position, "arm0.sh1 position not finite: nan"),
        (_beyond_limit, "position .* outside its limits"),
        (_jump, "rad in 0.01 s, beyond the rate limit 1 rad/s"),
        (_nan_load, "load not finite"),
        (_gain_above_full, "k_q_p outside \\[0, full gain\\]"),
    ],
)
def test_an_unsafe_command_is_withheld_and_stops_the_run(run_dir: Path, monkeypatch, corrupt, message):
    summary, _, links, dep = dry_run(load_policy(run_dir), monkeypatch, corrupt)
    assert summary["stop_reason"].startswith(f"unsafe command withheld at tick {BAD_TICK}: ")
    assert re.search(message, summary["stop_reason"]), summary["stop_reason"]
    record = links[0].record
    assert len(record) == summary["ticks_sent"] == BAD_TICK
    positions = np.array([m["position"] for m in record])
    assert np.isfinite(positions).all() and (positions <= dep.upper + 1e-9).all()
    assert np.abs(np.diff(positions, axis=0)).max() <= 1.0 / 100.0 + 1e-9


def test_a_command_unsafe_for_one_robot_reaches_none(run_dir: Path):
    """Every robot's command of a tick is built and checked before any is sent."""

    class Refusing(TwinLink):
        def command(self, setpoint: Setpoint, tick: int) -> dict:
            message = super().command(setpoint, tick)
            if tick == BAD_TICK:
                raise UnsafeCommand("refused by the test")
            return message

    dep = prepare(load_policy(run_dir), None, SAFETY)
    schedule, twin = Schedule(dep, 100.0, SAFETY, n_actions=2), Twin(dep, 100.0)
    first, second = TwinLink(twin, dep, SAFETY, 0), Refusing(twin, dep, SAFETY, 0)
    summary = run(dep, schedule, [first, second], twin, SAFETY, twin, twin_is_robot=True)
    assert summary["stop_reason"] == f"unsafe command withheld at tick {BAD_TICK}: refused by the test"
    assert len(first.record) == len(second.record) == BAD_TICK


def test_a_stop_before_the_first_tick_is_reported(run_dir: Path):
    """A robot failing before the schedule began (on main: AttributeError 'Schedule' has no 'total')."""

    class Failed(TwinLink):
        def failure(self) -> str | None:
            return "robot state stream ended"

    dep = prepare(load_policy(run_dir), None, SAFETY)
    schedule, twin = Schedule(dep, 100.0, SAFETY, n_actions=2), Twin(dep, 100.0)
    summary = run(dep, schedule, [Failed(twin, dep, SAFETY, 0)], twin, SAFETY, twin, twin_is_robot=True)
    assert summary["stop_reason"] == "robot state stream ended"
    assert summary["ticks_sent"] == 0 and summary["planned_ticks"] is None and summary["goal_distance_ratio"] is None


# ----------------------------------------------------------------------------- timing, on a simulated clock
class Clock:
    """``time`` for the loop and the twin: sleeping advances it exactly, ``delay`` adds a scheduling delay. No
    test below depends on how busy the machine is."""

    def __init__(self) -> None:
        self.now = 1000.0

    def perf_counter(self) -> float:
        return self.now

    def time(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        self.now += max(seconds, 0.0)

    def delay(self, seconds: float) -> None:
        self.now += seconds


class Timed(TwinLink):
    """A twin robot that records when each tick's command was sent; ``held[k]`` s pass after it sent tick k (the
    loop's thread held up by the machine)."""

    def __init__(self, clock: Clock, held: dict[int, float], *args) -> None:
        super().__init__(*args)
        self.clock, self.held, self.sent_at = clock, held, []

    def send(self, command: dict, tick: int) -> None:
        super().send(command, tick)
        self.sent_at.append(self.clock.now)
        self.clock.delay(self.held.get(tick, 0.0))


def timed_run(run_dir: Path, monkeypatch: pytest.MonkeyPatch, held: dict[int, float]) -> tuple[dict, np.ndarray]:
    """A two-action dry run on ``Clock``; returns its summary and each sent tick's time after tick 0's, s."""
    clock = Clock()
    monkeypatch.setattr(loop, "time", clock)
    monkeypatch.setattr(twin_module, "time", clock)
    dep = prepare(load_policy(run_dir), None, SAFETY)
    schedule, twin = Schedule(dep, 100.0, SAFETY, n_actions=2), Twin(dep, 100.0)
    link = Timed(clock, held, twin, dep, SAFETY, 0)
    summary = run(dep, schedule, [link], twin, SAFETY, twin, twin_is_robot=True)
    return summary, np.array(link.sent_at) - link.sent_at[0]


def test_ticks_go_out_on_the_rate_grid(run_dir: Path, monkeypatch: pytest.MonkeyPatch):
    summary, sent = timed_run(run_dir, monkeypatch, {})
    assert summary["completed"] and len(sent) == summary["planned_ticks"]
    np.testing.assert_allclose(sent, np.arange(len(sent)) / 100.0, rtol=0, atol=1e-9)  # tick k at k / 100 s
    assert summary["tick_lateness_ms"]["max"] < 1e-6 and summary["overruns"] == 0


def test_a_late_tick_is_caught_up_without_drift(run_dir: Path, monkeypatch: pytest.MonkeyPatch):
    """Held up 35 ms after tick 19, under the 100 ms command horizon: ticks 20-22 go out at once, 25 ms late at
    most, and tick 23 is back on the grid; none goes out early."""
    summary, sent = timed_run(run_dir, monkeypatch, {19: 0.035})
    grid = np.arange(len(sent)) / 100.0
    assert summary["completed"] and (sent >= grid - 1e-9).all()
    np.testing.assert_allclose(sent[20:23], grid[19] + 0.035, rtol=0, atol=1e-9)
    np.testing.assert_allclose(sent[23:], grid[23:], rtol=0, atol=1e-9)
    assert summary["tick_lateness_ms"]["max"] == pytest.approx(25.0) and summary["overruns"] == 2


def test_a_stall_longer_than_the_horizon_stops_and_is_not_resumed(run_dir: Path, monkeypatch: pytest.MonkeyPatch):
    """Held up 0.31 s after tick 29, so tick 30 would go out 0.3 s (three command horizons) late: the robot has
    stopped itself at the last message's end_time, so tick 30 is not sent, nor anything after it."""
    summary, sent = timed_run(run_dir, monkeypatch, {29: 0.31})
    assert summary["stop_reason"] == "control loop stalled for 300 ms"
    assert summary["ticks_sent"] == len(sent) == 30
    np.testing.assert_allclose(sent, np.arange(30) / 100.0, rtol=0, atol=1e-9)


def test_joint_state_that_stops_arriving_stops_the_loop_within_the_timeout_and_a_tick(
    run_dir: Path, monkeypatch: pytest.MonkeyPatch
):
    """A lost server whose streams go silent, no failure notice: the watchdog of --state-timeout-s bounds the stop
    (issue 34 measured 102 ms after a server loss, against 11-59 ms when the stream's failure is seen first)."""
    clock, last = Clock(), 30
    monkeypatch.setattr(loop, "time", clock)
    monkeypatch.setattr(twin_module, "time", clock)

    class Silent(TwinLink):
        def state(self):
            if len(self.record) < last:  # after tick `last`, the same old state
                self.frozen = super().state()
            return self.frozen

    safety = Safety(gain_ramp_s=0.05, state_timeout_s=0.105)
    dep = prepare(load_policy(run_dir), None, safety)
    schedule, twin = Schedule(dep, 100.0, safety, n_actions=2), Twin(dep, 100.0)
    summary = run(dep, schedule, [Silent(twin, dep, safety, 0)], twin, safety, twin, twin_is_robot=True)
    assert summary["stop_reason"] == "joint state of robot 0 is 110 ms old"
    assert summary["ticks_sent"] == last + 10  # the last state came with tick `last - 1`: 10 more ticks of 10 ms
