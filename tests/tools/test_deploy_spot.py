"""tools/deploy_spot.py against the MuJoCo twin and against a fake Spot served over real gRPC (TLS) on 127.0.0.1.

Stop-latency bounds checked here: after an E-stop the tool has stopped streaming and begun the safe
stop within ``STOP_BOUND_S``; after the robot's server disappears it has stopped within
``STOP_BOUND_S``, and every message's ``end_time`` lies at most ``command_horizon_s`` past its
arrival, so the robot itself stops that soon after the last message whatever the client does.
"""

from __future__ import annotations

import _thread
import json
import socket
import threading
import time
from pathlib import Path

import deploy_spot
import fake_spot
import numpy as np
import pytest
import torch
from bosdyn.api.spot import spot_constants_pb2
from spot_deploy.deployment import SPOT_JOINTS, DeployError, Safety, prepare
from spot_deploy.objects import UdpObjects
from spot_deploy.schedule import Schedule
from spot_deploy.spot_link import ARM_POINTS
from spot_deploy.twin import Twin, TwinLink

from jacta_rl.policy import load_policy
from jacta_rl.train import TrainConfig, Trainer
from jacta_warp.reference import foh_controls
from jacta_warp.task import load_task

TASK = "spot_box_grasp"
STOP_BOUND_S = 0.3
"""Largest time from an E-stop or a lost server to the tool's stop (E-stop poll 50 ms + one RPC + ticks)."""
FAST = ["--gain-ramp-s", "0.2", "--actions", "2"]
"""Short runs: 0.2 s gain ramp, two 0.4 s actions, 0.4 s final hold."""


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """An untrained spot_box_grasp policy saved by Trainer.save (the checkpoint format under test)."""
    out = tmp_path_factory.mktemp("run")
    trainer = Trainer(TASK, TrainConfig(epochs=0, device="cpu", rollouts=1, eval_episodes=1), out)
    trainer.save(out / "checkpoint.pt")
    return out


@pytest.fixture
def fake(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    """A fake Spot whose arm rests at the task's start pose (so the move phase is short)."""
    monkeypatch.setenv("BOSDYN_CLIENT_USERNAME", "user")
    monkeypatch.setenv("BOSDYN_CLIENT_PASSWORD", "password")
    robot = fake_spot.FakeSpot(tmp_path / "certs").start()
    pose = fake_spot.STAND.copy()
    pose[12:19] = load_task(TASK).start_qpos.numpy()[:7]
    robot.set_pose(pose)
    yield robot
    robot.shutdown()


def execute(run_dir: Path, robot: fake_spot.FakeSpot, out: Path, *extra: str) -> dict:
    args = ["--checkpoint", str(run_dir), "--hostname", "127.0.0.1", "--port", str(robot.port)]
    args += ["--robot-cert", str(robot.ca_path), "--execute", "--out", str(out), *FAST, *extra]
    return deploy_spot.main(args)


def execute_in_thread(run_dir: Path, robot: fake_spot.FakeSpot, out: Path) -> tuple[threading.Thread, dict]:
    result: dict = {}

    def target() -> None:
        result["summary"] = execute(run_dir, robot, out, "--actions", "20")

    thread = threading.Thread(target=target)
    thread.start()
    return thread, result


def wait_for_messages(robot: fake_spot.FakeSpot, count: int, timeout: float = 20.0) -> None:
    deadline = time.time() + timeout
    while len(robot.state.messages) < count:
        assert time.time() < deadline, f"fewer than {count} stream messages arrived"
        time.sleep(0.01)


# ----------------------------------------------------------------------------- offline pieces
def test_joint_order_is_the_sdk_order():
    by_index = sorted(spot_constants_pb2.JointIndex.items(), key=lambda kv: kv[1])
    sdk = [n.removeprefix("JOINT_INDEX_").lower().replace("a0_", "arm0.").replace("_", ".") for n, _ in by_index]
    assert list(SPOT_JOINTS) == sdk == list(fake_spot.JOINTS)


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


def test_dry_run_drives_the_twin_and_reports_the_stream(run_dir: Path, tmp_path: Path):
    summary = deploy_spot.main(["--checkpoint", str(run_dir), "--out", str(tmp_path), *FAST])
    assert summary["completed"] and summary["mode"] == "dry_run" and summary["actions"] == 2
    assert summary["goal_distance_ratio"] is not None and isinstance(summary["success"], bool)
    stream = json.loads((tmp_path / "stream.json").read_text())["spot"]
    assert stream["joints"] == list(load_task(TASK).spec.robot_joints)
    messages = stream["messages"]
    assert len(messages) == summary["planned_ticks"] == summary["ticks"]
    kp = np.array(messages[-1]["k_q_p"])
    np.testing.assert_allclose(messages[0]["k_q_p"], kp / 20, rtol=1e-6)  # ramp 0.2 s at 100 Hz
    assert {m["phase"] for m in messages} == {"ramp", "move", "policy", "hold"}
    assert all(m["end_time_ahead_s"] == 0.1 and m["velocity_safety_limit"] == 3.0 for m in messages)
    assert json.loads((tmp_path / "summary.json").read_text())["held_joints"][0]["joints"][0] == "fl.hx"


def test_watchdog_stops_on_non_finite_policy_output(run_dir: Path):
    safety = Safety(gain_ramp_s=0.05)
    policy = load_policy(run_dir)
    with torch.no_grad():
        policy.actor.mlp[-1].bias.fill_(float("nan"))
    dep = prepare(policy, None, safety)
    schedule = Schedule(dep, 100.0, safety, n_actions=2)
    twin = Twin(dep, 100.0)
    link = TwinLink(twin, dep, safety, 0)
    summary = deploy_spot.run(dep, schedule, [link], twin, safety, twin, twin_is_robot=True)
    assert summary["stop_reason"] == "non-finite policy output" and not summary["completed"]
    assert summary["ticks"] == schedule.policy_start + 1


def test_udp_object_source_and_its_staleness(run_dir: Path):
    safety = Safety()
    dep = prepare(load_policy(run_dir), None, safety)
    source = UdpObjects(dep, "udp://127.0.0.1:0")
    try:
        assert source.objects().received == -np.inf  # nothing yet: the loop reports "no object pose yet"
        sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        for x in (1.0, 1.01):
            packet = {"qpos": {"box": [x, 0.0, 0.25, 1.0, 0.0, 0.0, 0.0]}}
            sender.sendto(json.dumps(packet).encode(), source.address)
            time.sleep(0.05)
        deadline = time.time() + 2.0
        while source.objects().qpos.get("box", [0.0])[0] != 1.01:
            assert time.time() < deadline
            time.sleep(0.01)
        state = source.objects()
        assert 0.05 < state.qvel["box"][0] < 0.5 and np.allclose(state.qvel["box"][1:], 0.0)
        sender.close()
    finally:
        source.close()
    twin = Twin(dep, 100.0)
    empty = UdpObjects(dep, "udp://127.0.0.1:0")
    try:
        schedule = Schedule(dep, 100.0, Safety(gain_ramp_s=0.05), n_actions=1)
        link = TwinLink(twin, dep, safety, 0)
        summary = deploy_spot.run(dep, schedule, [link], empty, safety, twin, twin_is_robot=True)
    finally:
        empty.close()
    assert summary["stop_reason"] == "no object pose yet"


# ----------------------------------------------------------------------------- refusals
def test_bad_checkpoints_are_refused_clearly(run_dir: Path, tmp_path: Path):
    with pytest.raises(ValueError, match="no checkpoint at"):
        load_policy(tmp_path)
    (tmp_path / "checkpoint.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="cannot read checkpoint"):
        load_policy(tmp_path)
    state = torch.load(run_dir / "checkpoint.pt", weights_only=False)
    state["task"]["robot_joints"] = state["task"]["robot_joints"][::-1]
    torch.save(state, tmp_path / "checkpoint.pt")
    with pytest.raises(DeployError, match="robot_joints"):
        deploy_spot.main(["--checkpoint", str(tmp_path)])
    other = Trainer("box_push", TrainConfig(epochs=0, device="cpu", rollouts=1, eval_episodes=1), tmp_path / "bp")
    other.save(tmp_path / "bp" / "checkpoint.pt")
    with pytest.raises(DeployError, match="'pusher_x' is not a Spot joint"):
        deploy_spot.main(["--checkpoint", str(tmp_path / "bp")])


def test_robot_mismatches_are_refused_before_the_lease(run_dir: Path, tmp_path: Path, monkeypatch):
    monkeypatch.setenv("BOSDYN_CLIENT_USERNAME", "user")
    monkeypatch.setenv("BOSDYN_CLIENT_PASSWORD", "password")
    cases = (
        ({"arm": False}, "does not have"),
        ({"estop_endpoint": False}, "no E-stop endpoint"),
        ({"password": "other"}, "InvalidLogin"),
    )
    for kwargs, message in cases:
        robot = fake_spot.FakeSpot(tmp_path / "certs", **kwargs).start()
        try:
            with pytest.raises(Exception, match=message):
                execute(run_dir, robot, tmp_path / "out")
            assert "lease acquired" not in robot.events()
        finally:
            robot.shutdown()
    robot = fake_spot.FakeSpot(tmp_path / "certs").start()
    robot.estop()
    try:
        with pytest.raises(DeployError, match="E-stopped"):
            execute(run_dir, robot, tmp_path / "out")
    finally:
        robot.shutdown()
    with pytest.raises(DeployError, match="--hostname"):
        deploy_spot.main(["--checkpoint", str(run_dir), "--execute"])


# ----------------------------------------------------------------------------- the stream on the fake robot
def test_stream_rate_gains_limits_and_end_time(run_dir: Path, fake: fake_spot.FakeSpot, tmp_path: Path):
    summary = execute(run_dir, fake, tmp_path)
    assert summary["completed"], summary["stop_reason"]
    assert fake.events() == [
        "lease acquired",
        "power on",
        "stand",
        "joint control",
        "stream ended",
        "safe power off",
        "lease returned",
    ]
    messages = fake.state.messages
    assert len(messages) == summary["planned_ticks"]
    arrivals = np.array([m.received for m in messages])
    period = np.median(np.diff(arrivals))
    assert 0.009 < period < 0.011  # 100 Hz
    assert (arrivals[-1] - arrivals[0]) == pytest.approx((len(messages) - 1) / 100.0, rel=0.1)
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
        ahead = cmd.end_time.ToNanoseconds() * 1e-9 - (m.received + fake.skew)
        assert 0.0 < ahead <= 0.1 + 1e-3  # end_time in robot time, one horizon ahead
        assert cmd.velocity_safety_limit.value == 3.0 and list(cmd.velocity) == [0.0] * 19
    assert [m.request.joint_command.user_command_key for m in messages] == list(range(1, len(messages) + 1))
    q, _ = fake.joint_arrays()
    np.testing.assert_allclose(q[arm], positions[-1, arm], atol=0.05)  # the fake's joints followed


def test_estop_mid_run_stops_within_bound(run_dir: Path, fake: fake_spot.FakeSpot, tmp_path: Path):
    thread, result = execute_in_thread(run_dir, fake, tmp_path)
    wait_for_messages(fake, 60)
    fake.estop()
    thread.join(timeout=30)
    summary = result["summary"]
    estop = fake.event_time("estop")
    assert not summary["completed"] and ("E-stop" in summary["stop_reason"] or "closed" in summary["stop_reason"])
    assert summary["stopped_at"] - estop < STOP_BOUND_S
    late = [m for m in fake.state.messages if m.received > estop + STOP_BOUND_S]
    assert not late
    assert fake.events()[-1] == "lease returned"


def test_server_disconnect_mid_run_stops_within_bound(run_dir: Path, fake: fake_spot.FakeSpot, tmp_path: Path):
    thread, result = execute_in_thread(run_dir, fake, tmp_path)
    wait_for_messages(fake, 60)
    fake.shutdown()
    lost = fake.event_time("shutdown")
    thread.join(timeout=60)
    summary = result["summary"]
    assert not summary["completed"]
    assert summary["stopped_at"] - lost < STOP_BOUND_S, summary["stop_reason"]
    last = fake.state.messages[-1]
    assert last.request.joint_command.end_time.ToNanoseconds() * 1e-9 - (last.received + fake.skew) <= 0.1 + 1e-3


def test_ctrl_c_stops_and_returns_the_lease(run_dir: Path, fake: fake_spot.FakeSpot, tmp_path: Path):
    def interrupt() -> None:
        wait_for_messages(fake, 40)
        _thread.interrupt_main()

    threading.Thread(target=interrupt, daemon=True).start()
    # a 1 s horizon: a scheduling hiccup of the 2-core CI machine must not stop the run before the Ctrl-C
    # under test (the stall watchdog has its own test below)
    summary = execute(run_dir, fake, tmp_path, "--actions", "20", "--command-horizon-s", "1.0")
    assert summary["stop_reason"] == "interrupted (Ctrl-C)"
    assert fake.events()[-2:] == ["safe power off", "lease returned"]


def test_arm_trajectory_mode_without_joint_control(run_dir: Path, fake: fake_spot.FakeSpot, tmp_path: Path):
    summary = execute(run_dir, fake, tmp_path, "--mode", "arm-trajectory")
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


def test_two_robots_one_policy_and_an_estop_of_one_stops_both(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    """spot_stool_lift: joints ``spot1/...`` go to the first robot, ``spot2/...`` to the second."""
    monkeypatch.setenv("BOSDYN_CLIENT_USERNAME", "user")
    monkeypatch.setenv("BOSDYN_CLIENT_PASSWORD", "password")
    task = load_task("spot_stool_lift")
    out = tmp_path / "run"
    Trainer(task, TrainConfig(epochs=0, device="cpu", rollouts=1, eval_episodes=1), out).save(out / "checkpoint.pt")
    dry = deploy_spot.main(["--checkpoint", str(out), "--out", str(tmp_path / "dry"), *FAST])
    stream = json.loads((tmp_path / "dry" / "stream.json").read_text())
    assert sorted(stream) == ["spot1/", "spot2/"] and all(len(v["joints"]) == 7 for v in stream.values())
    assert dry["planned_ticks"] == 20 + 1 + 2 * 40 + 40  # ramp, (empty) move, two actions, hold
    robots = [fake_spot.FakeSpot(tmp_path / "certs").start() for _ in range(2)]  # one CA signs both
    for i, robot in enumerate(robots):
        pose = fake_spot.STAND.copy()
        pose[12:19] = task.start_qpos.numpy()[7 * i : 7 * i + 7]
        robot.set_pose(pose)
    result: dict = {}
    args = ["--checkpoint", str(out), "--execute", "--out", str(tmp_path / "deploy"), *FAST, "--actions", "20"]
    args += ["--robot-cert", str(robots[0].ca_path)]
    args += ["--hostname", f"spot1=127.0.0.1:{robots[0].port}", "--hostname", f"spot2=127.0.0.1:{robots[1].port}"]
    thread = threading.Thread(target=lambda: result.update(summary=deploy_spot.main(args)))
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
    run_dir: Path, fake: fake_spot.FakeSpot, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
):
    start_action = Schedule.start_action
    calls = []

    def stalling(self, q, action):
        calls.append(time.time())
        if len(calls) == 2:
            time.sleep(0.3)  # the loop stalls at the second action
        start_action(self, q, action)

    monkeypatch.setattr(Schedule, "start_action", stalling)
    summary = execute(run_dir, fake, tmp_path)
    assert summary["stop_reason"].startswith("control loop stalled")
    before = [m for m in fake.state.messages if m.received < calls[1]]
    assert len(before) == len(fake.state.messages)  # nothing is sent after the stall
    expired = fake.event_time("expired")
    last = before[-1].request.joint_command.end_time.ToNanoseconds() * 1e-9 - fake.skew
    assert last < expired < last + 0.02  # the robot froze its joints at the last end_time
    assert fake.events()[-1] == "lease returned"
