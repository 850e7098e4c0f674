"""The command schedule: the simulator's first-order hold sampled at the stream rate, clamped and rate-limited."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from jacta_rl.deploy.deployment import prepare
from jacta_rl.deploy.schedule import Schedule
from jacta_rl.deploy.settings import Safety
from jacta_rl.policy import load_policy
from jacta_warp.reference import foh_controls


def test_schedule_samples_the_simulators_first_order_hold(run_dir: Path):
    """At the simulator's control rate the stream is its FOH control sequence; at half the rate, every other one."""
    safety = Safety(max_joint_speed=1e3, limit_margin=0.0)
    dep = prepare(load_policy(run_dir), None, safety)
    task = dep.task
    control_rate = 1.0 / (task.timestep * task.control_substeps)
    rng = np.random.default_rng(0)
    q_start = task.start_qpos.double().numpy()
    for rate, stride in ((control_rate, 1), (control_rate / 2, 2)):
        schedule = Schedule(dep, rate, safety, n_actions=2)
        schedule.begin(schedule.start)
        tick = schedule.policy_start
        setpoint = schedule.start.copy()
        for _ in range(2):
            q = q_start.copy()
            q[task.robot_qpos.numpy()] += rng.uniform(-0.05, 0.05, dep.nu)
            action = rng.uniform(-1, 1, dep.nu)
            assert schedule.is_action_start(tick)
            schedule.start_action(q[task.robot_qpos.numpy()], action)
            stream = np.stack([schedule.setpoint(tick + c).positions for c in range(schedule.ticks_per_action)])
            alpha = task.action_magnitude.double().numpy()
            controls = foh_controls(task, q[None], setpoint[None], (action * alpha)[None], 1)[0]
            expected = controls[:: task.control_substeps][:, task.actuators.numpy()]
            np.testing.assert_allclose(stream, expected[stride - 1 :: stride], atol=1e-9)
            setpoint, tick = expected[-1], tick + schedule.ticks_per_action


def test_limits_clamp_and_rate_limit_every_step(run_dir: Path):
    safety = Safety(max_joint_speed=0.5)
    dep = prepare(load_policy(run_dir), None, safety)
    schedule = Schedule(dep, 100.0, safety, n_actions=3)
    schedule.begin(schedule.start)
    previous = schedule.start
    for tick in range(schedule.total):
        if schedule.is_action_start(tick):
            schedule.start_action(dep.upper + 1.0, np.ones(dep.nu))  # asks beyond every limit
        positions = schedule.setpoint(tick).positions
        assert (positions >= dep.lower - 1e-12).all() and (positions <= dep.upper + 1e-12).all()
        assert np.abs(positions - previous).max() <= 0.5 / 100.0 + 1e-12
        previous = positions
    assert schedule.clamped > 0
