"""The command against a fake Spot served over real gRPC (TLS) on 127.0.0.1 (jacta_rl.deploy.testing).

Stop-latency bounds checked here: after an E-stop the tool has stopped streaming and begun the safe
stop within ``STOP_BOUND_S``; after the robot's server disappears it has stopped within
``STOP_BOUND_S``, and every message's ``end_time`` lies at most ``command_horizon_s`` past its
arrival, so the robot itself stops that soon after the last message whatever the client does.
"""

from __future__ import annotations

import _thread
import json
import os
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from jacta_rl.deploy.cli import SAFE_STOP_NOTICE, deploy, main
from jacta_rl.deploy.deployment import SPOT_JOINTS, prepare
from jacta_rl.deploy.schedule import Schedule, Setpoint
from jacta_rl.deploy.settings import Safety
from jacta_rl.deploy.spot_link import ARM_POINTS, LEASE_CHECK_S, SpotLink
from jacta_rl.policy import load_policy
from jacta_rl.train import TrainConfig, Trainer
from jacta_warp.task import load_task

from .fake_robot import FAST, SPOT_EXTRA, UNHURRIED, execute_in_thread, robot_args, start_fake, wait_for_messages

pytest.importorskip("bosdyn.client", reason=SPOT_EXTRA)
from bosdyn.api.spot import spot_constants_pb2

from jacta_rl.deploy.testing import JOINTS, STAND, FakeSpot

STOP_BOUND_S = 0.3
"""Largest time from an E-stop or a lost server to the tool's stop (E-stop poll 50 ms + one RPC + ticks)."""
SAFE_STOP = {
    "stream": "ended: STATUS_OK",
    "power": "off (safe power off, robot reports motors off)",
    "lease": "returned",
}
"""``summary["safe_stop"]`` of a robot after a run that ended as planned (besides ``commands_sent``)."""


def test_joint_order_is_the_sdk_order():
    by_index = sorted(spot_constants_pb2.JointIndex.items(), key=lambda kv: kv[1])
    sdk = [n.removeprefix("JOINT_INDEX_").lower().replace("a0_", "arm0.").replace("_", ".") for n, _ in by_index]
    assert list(SPOT_JOINTS) == sdk == list(JOINTS)


def built_at(message) -> float:
    """Host time at which the tool built a stream message (its header's request_timestamp), s: unlike the
    arrival time, gRPC's delivery under load does not move it."""
    return message.request.header.request_timestamp.ToNanoseconds() * 1e-9


@pytest.mark.parametrize("hiccup", [(0, 0.0), (10, 0.06)], ids=["steady", "bursty arrivals"])
def test_stream_rate_gains_limits_and_end_time(
    run_dir: Path, execute, tmp_path: Path, credentials: None, hiccup: tuple[int, float]
):
    """The stream's timing is read from the messages themselves, not from when they arrived. ``bursty arrivals``:
    the fake reads nothing for 60 ms after every 10th message, so most arrive in bunches, as on a busy machine
    (the median arrival period fell to 8.5 ms there). The watchdogs wait 1 s (state age, command horizon): on a
    loaded 2-core machine a 0.1 s horizon lets the robot stop itself mid-run, which test_loop.py checks."""
    fake = start_fake(tmp_path / "certs", stream_hiccup=hiccup)
    try:
        summary = execute(fake, tmp_path / "out", *UNHURRIED)
    finally:
        fake.shutdown()
    assert summary["completed"], summary["stop_reason"]
    assert fake.events() == [
        "login",
        "lease acquired",
        "power on",
        "stand",
        "joint control",
        "stream ended",
        "safe power off",
        "lease returned",
        "shutdown",
    ]
    messages = fake.state.messages
    assert len(messages) == summary["planned_ticks"] == summary["ticks_sent"]
    assert summary["safe_stop"]["spot"] == {"commands_sent": len(messages), **SAFE_STOP}
    assert summary["safe_stop_confirmed"] and summary["completed"]
    assert [m.request.joint_command.user_command_key for m in messages] == list(range(1, len(messages) + 1))
    # 100 Hz: tick k is built at its slot k / 100 s after the start, or late by the loop's scheduling delay, which
    # does not add up (test_loop.py); the typical offset from the grid is the same in both halves of the run, where
    # a 97 Hz stream's would grow by 20 ms
    offsets = np.array([built_at(m) for m in messages]) - np.arange(len(messages)) / 100.0
    half = len(offsets) // 2
    assert abs(np.median(offsets[half:]) - np.median(offsets[:half])) < 0.02
    dep = prepare(load_policy(run_dir), None, Safety())
    arm = slice(12, 19)
    first = messages[0].request.joint_command
    assert len(first.gains.k_q_p) == 19 and len(first.gains.k_qd_p) == 19
    np.testing.assert_allclose(np.array(first.gains.k_q_p)[arm], dep.kp / 20, rtol=1e-6)  # ramp starts at 1/20
    np.testing.assert_allclose(np.array(first.gains.k_q_p)[:3], [624 / 20, 936 / 20, 286 / 20], rtol=1e-6)
    np.testing.assert_allclose(np.array(messages[-1].request.joint_command.gains.k_q_p)[arm], dep.kp, rtol=1e-6)
    positions = np.array([m.request.joint_command.position for m in messages])
    assert (positions[:, arm] >= dep.lower - 1e-6).all() and (positions[:, arm] <= dep.upper + 1e-6).all()
    low, high = dep.task.ctrl_lower.numpy(), dep.task.ctrl_upper.numpy()
    schedule = Schedule(dep, 100.0, Safety(gain_ramp_s=0.2), n_actions=2)
    schedule.begin(positions[0, arm].astype(np.float64))
    policy = positions[schedule.policy_start :, arm]  # the two actions and the final hold
    assert (policy >= low - 1e-6).all() and (policy <= high + 1e-6).all()
    assert np.abs(np.diff(positions[:, arm], axis=0)).max() <= 1.0 / 100.0 + 1e-9
    legs = positions[:, :12]
    np.testing.assert_allclose(legs, np.broadcast_to(legs[0], legs.shape))  # held at their activation pose
    for m in messages:
        cmd = m.request.joint_command
        end = cmd.end_time.ToNanoseconds() * 1e-9 - fake.skew  # robot time -> host time
        assert 1.0 - 1e-6 <= end - built_at(m) <= 1.0 + 0.02  # one horizon after it was built, in robot time
        assert end - m.received <= 1.0 + 1e-3  # (the fake refuses one that arrives after its end_time)
        assert cmd.velocity_safety_limit.value == 3.0 and list(cmd.velocity) == [0.0] * 19
    q, _ = fake.joint_arrays()
    np.testing.assert_allclose(q[arm], positions[-1, arm], atol=0.05)  # the fake's joints followed


def test_estop_mid_run_stops_within_bound(run_dir: Path, fake: FakeSpot, tmp_path: Path):
    thread, result = execute_in_thread(run_dir, fake, tmp_path / "out", *UNHURRIED)
    wait_for_messages(fake, 60)
    fake.estop()
    thread.join(timeout=30)
    summary = result["summary"]
    estop = fake.event_time("estop")
    assert not summary["completed"] and ("E-stop" in summary["stop_reason"] or "closed" in summary["stop_reason"])
    assert summary["stopped_at"] - estop < STOP_BOUND_S
    assert not [m for m in fake.state.messages if built_at(m) > estop + STOP_BOUND_S]
    assert fake.events()[-1] == "lease returned"
    outcome = summary["safe_stop"]["spot"]
    assert outcome["stream"].startswith("ended: ") and outcome["power"] == "off (robot reports motors off)"
    assert outcome["lease"] == "returned" and summary["safe_stop_confirmed"]


def test_server_disconnect_mid_run_stops_within_bound(run_dir: Path, fake: FakeSpot, tmp_path: Path):
    thread, result = execute_in_thread(run_dir, fake, tmp_path / "out")
    wait_for_messages(fake, 60)
    fake.shutdown()
    lost = fake.event_time("shutdown")
    thread.join(timeout=60)
    summary = result["summary"]
    assert not summary["completed"]
    assert summary["stopped_at"] - lost < STOP_BOUND_S, summary["stop_reason"]
    last = fake.state.messages[-1]
    assert last.request.joint_command.end_time.ToNanoseconds() * 1e-9 - (last.received + fake.skew) <= 0.1 + 1e-3
    outcome = summary["safe_stop"]["spot"]  # nothing could be confirmed by a robot that is gone
    assert outcome["power"].startswith("unknown") and outcome["lease"].startswith("not returned")
    assert not summary["safe_stop_confirmed"]


def test_a_lease_taken_by_another_client_stops_the_run(run_dir: Path, fake: FakeSpot, tmp_path: Path):
    """bosdyn's keep-alive only logs a failed RetainLease: the tool streamed to the end of the run (8 s more here)
    under a lease another client held, and reported it completed with the lease returned."""
    thread, result = execute_in_thread(run_dir, fake, tmp_path / "out", *UNHURRIED)
    wait_for_messages(fake, 60)
    fake.take_lease("tablet")
    taken = fake.event_time("lease taken")
    thread.join(timeout=30)
    summary = result["summary"]
    assert not summary["completed"] and summary["stop_reason"].startswith("lease lost: RetainLease failed")
    assert summary["stopped_at"] - taken < LEASE_CHECK_S + STOP_BOUND_S
    assert not [m for m in fake.state.messages if built_at(m) > taken + LEASE_CHECK_S + STOP_BOUND_S]
    outcome = summary["safe_stop"]["spot"]
    assert outcome["lease"].startswith("not returned") and not summary["safe_stop_confirmed"]
    assert "lease return refused" in fake.events() and "lease returned" not in fake.events()


def test_ctrl_c_stops_and_returns_the_lease(fake: FakeSpot, execute, tmp_path: Path):
    def interrupt() -> None:
        wait_for_messages(fake, 40)
        _thread.interrupt_main()

    threading.Thread(target=interrupt, daemon=True).start()
    summary = execute(fake, tmp_path / "out", "--actions", "20", *UNHURRIED)
    assert summary["stop_reason"] == "interrupted (Ctrl-C)"
    assert fake.events()[-2:] == ["safe power off", "lease returned"]


def test_ctrl_c_again_during_the_safe_stop_is_ignored_and_the_run_ends_with_its_report(
    fake: FakeSpot, run_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys
):
    """A second Ctrl-C as the safe stop began raised inside it: the robot was left powered with its lease, and the
    tool exited 130 saying "interrupted before the control loop; nothing was written" (docs: exit 1 once a lease
    is held, with a report)."""
    close = SpotLink.close

    def close_and_ctrl_c_again(link: SpotLink) -> None:
        os.kill(os.getpid(), signal.SIGINT)  # Ctrl-C again, as the safe stop begins
        close(link)

    def first_ctrl_c() -> None:
        wait_for_messages(fake, 40)
        os.kill(os.getpid(), signal.SIGINT)  # a real signal: the main thread's handler takes it

    monkeypatch.setattr(SpotLink, "close", close_and_ctrl_c_again)
    threading.Thread(target=first_ctrl_c, daemon=True).start()
    out = tmp_path / "out"
    assert main(robot_args(run_dir, fake, out, "--actions", "20", *UNHURRIED)) == 1
    summary = json.loads((out / "summary.json").read_text())
    assert summary["stop_reason"] == "interrupted (Ctrl-C)" and summary["safe_stop_confirmed"]
    assert fake.events()[-2:] == ["safe power off", "lease returned"]
    assert capsys.readouterr().err.strip().splitlines() == [SAFE_STOP_NOTICE]


def test_arm_trajectory_mode_without_joint_control(fake: FakeSpot, execute, tmp_path: Path):
    summary = execute(fake, tmp_path / "out", "--mode", "arm-trajectory", *UNHURRIED)
    assert summary["completed"], summary["stop_reason"]
    assert not fake.state.messages and "joint control" not in fake.events()
    moves = [c for _, c in fake.state.commands if c.synchronized_command.arm_command.HasField("arm_joint_move_command")]
    assert len(moves) == 5  # ramp, move, two actions, hold
    for move in moves:
        trajectory = move.synchronized_command.arm_command.arm_joint_move_command.trajectory
        assert 1 <= len(trajectory.points) <= ARM_POINTS
        assert trajectory.maximum_velocity.value == 3.0
        assert move.synchronized_command.gripper_command.HasField("claw_gripper_command")
    assert fake.events()[-1] == "lease returned"
    assert summary["safe_stop"]["spot"] == {
        "commands_sent": 5,
        "stream": "not started",
        **{k: SAFE_STOP[k] for k in ("power", "lease")},
    }


def test_two_robots_one_policy_and_an_estop_of_one_stops_both(tmp_path: Path, credentials: None):
    """spot_stool_lift: joints ``spot1/...`` go to the first robot, ``spot2/...`` to the second."""
    task = load_task("spot_stool_lift")
    out = tmp_path / "run"
    Trainer(task, TrainConfig(epochs=1, device="cpu", rollouts=1, eval_episodes=1), out).save(out / "checkpoint.pt")
    dry = deploy(["--checkpoint", str(out), "--out", str(tmp_path / "dry"), *FAST])
    stream = json.loads((tmp_path / "dry" / "stream.json").read_text())
    assert sorted(stream) == ["spot1/", "spot2/"] and all(len(v["joints"]) == 7 for v in stream.values())
    assert dry["planned_ticks"] == 20 + 1 + 2 * 40 + 40  # ramp, (empty) move, two actions, hold
    robots = [FakeSpot(tmp_path / "certs").start() for _ in range(2)]  # one CA signs both
    for i, robot in enumerate(robots):
        pose = STAND.copy()
        pose[12:19] = task.start_qpos.numpy()[7 * i : 7 * i + 7]
        robot.set_pose(pose)
    result: dict = {}
    args = ["--checkpoint", str(out), "--execute", "--out", str(tmp_path / "deploy"), *FAST, "--actions", "20"]
    args += UNHURRIED
    args += ["--robot-cert", str(robots[0].ca_path)]
    args += ["--hostname", f"spot1=127.0.0.1:{robots[0].port}", "--hostname", f"spot2=127.0.0.1:{robots[1].port}"]
    thread = threading.Thread(target=lambda: result.update(summary=deploy(args)))
    try:
        thread.start()
        wait_for_messages(robots[0], 40)
        wait_for_messages(robots[1], 40)
        robots[1].estop()
        thread.join(timeout=30)
    finally:
        for robot in robots:
            robot.shutdown()
    summary = result["summary"]
    assert not summary["completed"] and summary["stopped_at"] - robots[1].event_time("estop") < STOP_BOUND_S
    for i, robot in enumerate(robots):
        assert robot.events()[-2:] == ["lease returned", "shutdown"]
        arm = np.array(robot.state.messages[5].request.joint_command.position)[12:19]
        np.testing.assert_allclose(arm, task.start_qpos.numpy()[7 * i : 7 * i + 7], atol=0.03)


def test_a_stalled_loop_lets_the_robot_stop_and_is_not_resumed(
    fake: FakeSpot, execute, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
):
    """A 1 s stall against a 0.5 s command horizon (margins a busy machine's scheduling delays do not reach; the
    loop's own timing, at the default 0.1 s, is checked on a simulated clock in test_loop.py)."""
    start_action = Schedule.start_action
    calls = []

    def stalling(self, q, action):
        calls.append(time.time())
        if len(calls) == 2:
            time.sleep(1.0)  # the loop stalls at the second action
        start_action(self, q, action)

    monkeypatch.setattr(Schedule, "start_action", stalling)
    summary = execute(fake, tmp_path / "out", "--state-timeout-s", "1.0", "--command-horizon-s", "0.5")
    assert summary["stop_reason"].startswith("control loop stalled")
    messages = fake.state.messages
    assert len(messages) == summary["ticks_sent"] and summary["actions"] == 1  # the stalled tick is not sent
    # nothing is built after the stall began (the messages' own timestamps: gRPC may deliver one queued before it
    # later)
    assert all(built_at(m) < calls[1] for m in messages)
    last = messages[-1].request.joint_command.end_time.ToNanoseconds() * 1e-9 - fake.skew
    assert fake.event_time("expired") > last  # the robot froze its joints after the last end_time, not before
    assert fake.events()[-1] == "lease returned"


# ----------------------------------------------------------------------------- outgoing-command check, truthful summary
def test_an_unsafe_command_never_reaches_the_robot(
    fake: FakeSpot, execute, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
):
    """A NaN setpoint injected at tick 30 (mid move) is withheld; the robot gets 30 good messages, then the safe
    stop (on main the NaN went out: a NaN --max-joint-speed sent NaN joint commands)."""
    setpoint = Schedule.setpoint

    def corrupted(self, tick: int, with_load: bool = True) -> Setpoint:
        good = setpoint(self, tick, with_load)
        return Setpoint(good.positions * np.nan, good.gain_scale, good.load, good.phase) if tick == 30 else good

    monkeypatch.setattr(Schedule, "setpoint", corrupted)
    summary = execute(fake, tmp_path / "out", *UNHURRIED)
    assert summary["stop_reason"] == "unsafe command withheld at tick 30: arm0.sh0 position not finite: nan"
    messages = [m.request.joint_command for m in fake.state.messages]
    assert len(messages) == summary["ticks_sent"] == 30
    assert all(np.isfinite([*c.position, *c.load, *c.gains.k_q_p, *c.gains.k_qd_p]).all() for c in messages)
    assert fake.events()[-3:] == ["stream ended", "safe power off", "lease returned"]
    assert summary["safe_stop"]["spot"] == {"commands_sent": 30, **SAFE_STOP} and summary["safe_stop_confirmed"]


def test_an_unsafe_arm_command_is_withheld(fake: FakeSpot, execute, tmp_path: Path, monkeypatch):
    """Arm-trajectory mode: a segment whose knot jumps beyond the rate limit is not sent."""
    preview = Schedule.preview

    def jumping(self, tick: int, count: int) -> np.ndarray:
        points = preview(self, tick, count)
        return points + 0.5 if tick > 0 else points  # the ramp goes out, the move does not

    monkeypatch.setattr(Schedule, "preview", jumping)
    summary = execute(fake, tmp_path / "out", "--mode", "arm-trajectory", *UNHURRIED)
    assert "beyond the rate limit" in summary["stop_reason"] or "outside its limits" in summary["stop_reason"]
    moves = [c for _, c in fake.state.commands if c.synchronized_command.arm_command.HasField("arm_joint_move_command")]
    assert len(moves) == summary["safe_stop"]["spot"]["commands_sent"] == 1
    assert summary["safe_stop_confirmed"]


def test_a_failed_lease_return_is_reported_not_claimed(run_dir: Path, tmp_path: Path, credentials, capsys):
    """On main the summary said "lease returned" while ReturnLease failed, and the exit code was 0."""
    robot = start_fake(tmp_path / "certs", fail_lease_return=True)
    try:
        rc = main(robot_args(run_dir, robot, tmp_path / "out", *UNHURRIED))
    finally:
        robot.shutdown()
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["completed"] and rc == 1
    lease = summary["safe_stop"]["spot"]["lease"]
    assert lease.startswith("not returned: ") and "lease service unavailable" in lease
    assert not summary["safe_stop_confirmed"] and "lease returned" not in summary["events"]["spot"]
    assert "lease return failed" in robot.events() and "lease returned" not in robot.events()
    assert "SAFE STOP NOT CONFIRMED" in capsys.readouterr().out
