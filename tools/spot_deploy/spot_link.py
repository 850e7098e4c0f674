"""One Spot through bosdyn-client 5.x: checks, lease, power and posture, then joint streaming or arm
trajectories, always ending in a safe state with the lease returned."""

from __future__ import annotations

import getpass
import os
import queue
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from spot_deploy.deployment import (
    SPOT_JOINTS,
    DeployError,
    Deployment,
    Robot,
    Safety,
)
from spot_deploy.schedule import Schedule, Setpoint
from spot_deploy.twin import JointState

ARM_POINTS = 10
"""Most knots per ArmJointMoveCommand: segments are straight lines in joint space (a hold's ramp,
the move to the start pose), so knots at the ends and evenly between lose nothing."""

HOLD_GAINS = {
    "hx": (624.0, 5.2),
    "hy": (936.0, 5.2),
    "kn": (286.0, 2.04),
    "sh0": (1020.0, 10.2),
    "sh1": (255.0, 15.3),
    "el0": (204.0, 10.2),
    "el1": (102.0, 2.04),
    "wr0": (102.0, 2.04),
    "wr1": (102.0, 2.04),
    "f1x": (16.0, 0.32),
}
"""(k_q_p N·m/rad, k_qd_p N·m·s/rad) per joint kind for joints the policy does not drive: the Spot
SDK joint-control example's position-control gains."""


@dataclass(frozen=True, kw_only=True)
class Connection:
    """How to reach the robots: port and certificate of their gRPC endpoints, and the credentials."""

    port: int = 443
    cert: Path | None = None
    """PEM file of the CA that signed the robots' certificates (None: the one bosdyn-client ships)."""
    username: str = ""
    password: str = field(default="", repr=False)
    timeout_s: float = 5.0
    """Timeout of each unary RPC, s."""


def credentials() -> tuple[str, str]:
    """BOSDYN_CLIENT_USERNAME / BOSDYN_CLIENT_PASSWORD from the environment, else asked for."""
    username = os.environ.get("BOSDYN_CLIENT_USERNAME") or input("Spot username: ")
    password = os.environ.get("BOSDYN_CLIENT_PASSWORD") or getpass.getpass("Spot password: ")
    return username, password


class SpotLink:
    """One Spot through bosdyn-client: checks, lease, power, posture, then joint streaming or arm
    trajectories; ``close`` always ends the stream, brings the robot to a safe state and returns the lease.

    Args:
        robot: prefix and hostname.
        dep: the deployment (its joints of ``robot`` are this link's).
        index: the robot's index in ``dep.robots``.
        schedule: the loop's schedule (``arm-trajectory`` previews whole segments of it).
        mode: ``joint-stream`` (joint-control licence) or ``arm-trajectory`` (ArmJointMoveCommand per segment).
        posture: ``stand`` or ``sit`` before control starts.
    """

    def __init__(
        self,
        robot: Robot,
        dep: Deployment,
        index: int,
        schedule: Schedule,
        safety: Safety,
        connection: Connection,
        mode: Literal["joint-stream", "arm-trajectory"],
        posture: Literal["stand", "sit"],
    ):
        self.spec, self.dep, self.index, self.schedule = robot, dep, index, schedule
        self.safety, self.connection, self.mode, self.posture = safety, connection, mode, posture
        self.joints = dep.joints_of(index)
        self.events: list[str] = []
        """What the link did, in order (connect, lease, power, ..., lease returned)."""
        self._failure: str | None = None
        self._closing = threading.Event()
        self._latest: JointState | None = None
        self._state_lock = threading.Lock()
        self._queue: queue.Queue = queue.Queue()
        self._threads: list[threading.Thread] = []
        self._keepalive = None
        self._stream_thread: threading.Thread | None = None
        self._state_call = None
        self._sent = 0
        self.stream_closed_at: float | None = None
        """time.time() when this link ended its command stream."""

    # ------------------------------------------------------------------------- setup
    def connect(self) -> None:
        """Authenticate, time sync, E-stop checks and the joint check; takes nothing over yet."""
        import bosdyn.client
        from bosdyn.api import estop_pb2
        from bosdyn.client.estop import EstopClient
        from bosdyn.client.robot_command import RobotCommandClient, RobotCommandStreamingClient
        from bosdyn.client.robot_state import RobotStateClient, RobotStateStreamingClient

        c = self.connection
        sdk = bosdyn.client.create_standard_sdk("jacta-deploy-spot")
        if c.cert is not None:
            sdk.load_robot_cert(str(c.cert))
        sdk.register_service_client(RobotCommandStreamingClient)
        sdk.register_service_client(RobotStateStreamingClient)
        self.robot = sdk.create_robot(self.spec.hostname)
        self.robot.update_secure_channel_port(self.spec.port or c.port)
        self.robot.authenticate(c.username, c.password, timeout=c.timeout_s)
        self.robot.time_sync.wait_for_sync(timeout_sec=c.timeout_s)
        self._log(f"connected to {self.robot.get_id().serial_number}, time synced")
        self.estop_client = self.robot.ensure_client(EstopClient.default_service_name)
        status = self.estop_client.get_status(timeout=c.timeout_s)
        if status.stop_level != estop_pb2.ESTOP_LEVEL_NONE:
            raise DeployError(f"{self.spec.hostname} is E-stopped; release the E-stop first")
        if not status.endpoints:
            raise DeployError(f"{self.spec.hostname} has no E-stop endpoint: start an E-stop client first")
        self.state_client = self.robot.ensure_client(RobotStateClient.default_service_name)
        self.command_client = self.robot.ensure_client(RobotCommandClient.default_service_name)
        names = [j.name for j in self.state_client.get_robot_state(timeout=c.timeout_s).kinematic_state.joint_states]
        self.n_joints = len(names)
        if tuple(names) != SPOT_JOINTS[: len(names)] or len(names) not in (12, 19):
            raise DeployError(f"{self.spec.hostname} reports joints {names}, not Spot's {SPOT_JOINTS[:12]} (+ arm)")
        missing = [SPOT_JOINTS[i] for i in self.dep.sdk_index[self.joints] if i >= self.n_joints]
        if missing:
            raise DeployError(f"checkpoint drives {missing}, which {self.spec.hostname} does not have")
        if self.mode == "arm-trajectory" and not set(self.dep.sdk_index[self.joints]) <= set(range(12, 19)):
            raise DeployError("--mode arm-trajectory needs a task that drives only arm joints")
        self._log(f"joints match ({self.n_joints} joints)")

    def take_over(self) -> None:
        """Lease (kept alive), power on, posture, state feed, E-stop watch; joint mode starts its stream."""
        from bosdyn.client.lease import LeaseClient, LeaseKeepAlive
        from bosdyn.client.robot_command import blocking_sit, blocking_stand

        lease_client = self.robot.ensure_client(LeaseClient.default_service_name)
        self._keepalive = LeaseKeepAlive(lease_client, must_acquire=True, return_at_exit=True)
        self._log("lease acquired")
        self.robot.power_on(timeout_sec=20)
        self._log("powered on")
        (blocking_stand if self.posture == "stand" else blocking_sit)(self.command_client, timeout_sec=10)
        self._log(f"posture {self.posture}")
        self._start_thread(self._watch_estop)
        self._start_thread(self._stream_state if self.mode == "joint-stream" else self._poll_state)
        deadline = time.perf_counter() + self.connection.timeout_s
        while self._latest is None and self._failure is None:
            if time.perf_counter() > deadline:
                raise DeployError(f"{self.spec.hostname}: no joint state within {self.connection.timeout_s} s")
            time.sleep(0.005)

    def _start_thread(self, target) -> None:
        thread = threading.Thread(target=target, daemon=True)
        thread.start()
        self._threads.append(thread)

    def _log(self, event: str) -> None:
        self.events.append(event)
        print(f"[{self.spec.prefix or 'spot'}] {event}", flush=True)

    def _fail(self, reason: str) -> None:
        if self._failure is None and not self._closing.is_set():
            self._failure = reason

    # ------------------------------------------------------------------------- background feeds
    def _stream_state(self) -> None:
        from bosdyn.client.robot_state import RobotStateStreamingClient

        client = self.robot.ensure_client(RobotStateStreamingClient.default_service_name)
        try:
            self._state_call = client.get_robot_state_stream()
            for message in self._state_call:
                js = message.joint_states
                state = JointState(np.array(js.position), np.array(js.velocity), np.array(js.load), time.perf_counter())
                if state.position.size != self.n_joints or not np.isfinite(state.position).all():
                    self._fail(f"robot state stream sent {state.position.size} joints or non-finite values")
                with self._state_lock:
                    self._latest = state
                if self._closing.is_set():
                    return
            self._fail("robot state stream ended")
        except Exception as err:
            self._fail(f"robot state stream failed: {type(err).__name__}: {err}")

    def _poll_state(self) -> None:
        period = min(0.02, self.safety.state_timeout_s / 4)
        while not self._closing.is_set():
            try:
                joints = self.state_client.get_robot_state(timeout=self.safety.state_timeout_s).kinematic_state
            except Exception as err:
                self._fail(f"robot state request failed: {type(err).__name__}: {err}")
                return
            js = joints.joint_states
            state = JointState(
                np.array([j.position.value for j in js]),
                np.array([j.velocity.value for j in js]),
                np.array([j.load.value for j in js]),
                time.perf_counter(),
            )
            with self._state_lock:
                self._latest = state
            time.sleep(period)

    def _watch_estop(self) -> None:
        from bosdyn.api import estop_pb2

        while not self._closing.wait(self.safety.estop_poll_s):
            try:
                level = self.estop_client.get_status(timeout=max(4 * self.safety.estop_poll_s, 0.2)).stop_level
            except Exception as err:
                self._fail(f"E-stop status unavailable: {type(err).__name__}: {err}")
                return
            if level != estop_pb2.ESTOP_LEVEL_NONE:
                self._fail(f"E-stop ({estop_pb2.EstopStopLevel.Name(level)})")
                return

    # ------------------------------------------------------------------------- Link
    def state(self) -> JointState:
        with self._state_lock:
            return self._latest

    def failure(self) -> str | None:
        return self._failure

    def send(self, setpoint: Setpoint, joints: np.ndarray, tick: int) -> None:
        if tick == 0:
            state = self.state()
            self._hold, self._load0 = state.position.copy(), state.load.copy()
        if self.mode == "joint-stream":
            self._queue.put(self._joint_request(setpoint, tick))
            if tick == 0:
                self._start_stream()
        elif tick in self._segment_starts():
            self._arm_segment(tick)

    def _joint_request(self, setpoint: Setpoint, tick: int):
        from bosdyn.api import robot_command_pb2
        from bosdyn.util import set_timestamp_from_now

        n, s, sdk = self.n_joints, setpoint.gain_scale, self.dep.sdk_index[self.joints]
        position, load = self._hold[:n].copy(), self._load0[:n].copy()
        kinds = [SPOT_JOINTS[i].rpartition(".")[2] for i in range(n)]
        kp = np.array([HOLD_GAINS[k][0] for k in kinds])
        kd = np.array([HOLD_GAINS[k][1] for k in kinds])
        position[sdk] = setpoint.positions[self.joints]
        load[sdk] = (1.0 - s) * load[sdk] + s * setpoint.load[self.joints]
        kp[sdk], kd[sdk] = self.dep.kp[self.joints], self.dep.kv[self.joints]
        request = robot_command_pb2.JointControlStreamRequest()
        request.header.client_name = "jacta-deploy-spot"
        set_timestamp_from_now(request.header.request_timestamp)
        command = request.joint_command
        command.position.extend(position.tolist())
        command.velocity.extend([0.0] * n)
        command.load.extend(load.tolist())
        command.gains.k_q_p.extend((s * kp).tolist())
        command.gains.k_qd_p.extend((s * kd).tolist())
        command.end_time.CopyFrom(
            self.robot.time_sync.robot_timestamp_from_local_secs(time.time() + self.safety.command_horizon_s)
        )
        command.velocity_safety_limit.value = self.safety.velocity_limit
        command.user_command_key = tick + 1
        return request

    def _requests(self) -> Iterator:
        while True:
            request = self._queue.get()
            if request is None:
                return
            self._sent += 1
            yield request

    def _start_stream(self) -> None:
        from bosdyn.client.robot_command import RobotCommandBuilder, RobotCommandStreamingClient

        client = self.robot.ensure_client(RobotCommandStreamingClient.default_service_name)

        def stream() -> None:
            try:
                response = client.send_joint_control_commands(self._requests())
                self._fail(f"robot closed the command stream: {response.message or response.status}")
            except Exception as err:
                self._fail(f"command stream failed: {type(err).__name__}: {err}")

        self._stream_thread = threading.Thread(target=stream, daemon=True)
        self._stream_thread.start()
        deadline = time.perf_counter() + self.connection.timeout_s
        while self._sent == 0 and self._failure is None and time.perf_counter() < deadline:
            time.sleep(0.001)
        self.command_client.robot_command(RobotCommandBuilder.joint_command(), timeout=self.connection.timeout_s)
        self._log("joint control active")

    def _segment_starts(self) -> set[int]:
        sch = self.schedule
        actions = range(sch.policy_start, sch.total - sch.n_hold, sch.ticks_per_action)
        return {0, sch.n_ramp, *actions, sch.total - sch.n_hold}

    def _arm_segment(self, tick: int) -> None:
        """One ArmJointMoveCommand through this segment's setpoints (and the gripper's last one)."""
        from bosdyn.client.robot_command import RobotCommandBuilder

        ends = [*sorted(t for t in self._segment_starts() if t > tick), self.schedule.total]
        points = self.schedule.preview(tick, ends[0] - tick)[:, self.joints]
        keep = np.unique(np.linspace(0, len(points) - 1, min(len(points), ARM_POINTS)).round().astype(int))
        sdk = list(self.dep.sdk_index[self.joints])
        full = np.repeat(self._hold[None, 12:19], len(keep), axis=0)
        full[:, [i - 12 for i in sdk]] = points[keep]
        times = ((keep + 1) / self.schedule.rate).tolist()
        command = RobotCommandBuilder.arm_joint_move_helper(
            joint_positions=full[:, :6].tolist(), times=times, max_vel=self.safety.velocity_limit
        )
        if 18 in sdk:
            command = RobotCommandBuilder.claw_gripper_open_angle_command(full[-1, 6], build_on_command=command)
        end = time.time() + times[-1] + self.safety.command_horizon_s
        self.command_client.robot_command(command, end_time_secs=end, timeout=self.connection.timeout_s)

    # ------------------------------------------------------------------------- stop
    def close(self) -> None:
        """End the stream, sit and power off safely (unless E-stopped), return the lease. Never raises."""
        self._closing.set()
        self._queue.put(None)
        if self._stream_thread is not None:
            self._stream_thread.join(timeout=2.0)
        self.stream_closed_at = time.time()
        self._log("command stream closed")
        robot = getattr(self, "robot", None)
        try:
            if self._keepalive is not None and robot.is_powered_on(timeout=self.connection.timeout_s):
                robot.power_off(cut_immediately=False, timeout_sec=20)
                self._log("sat down and powered off")
        except Exception as err:
            self._log(f"safe power off failed: {type(err).__name__}: {err}")
        finally:
            if self._keepalive is not None:
                self._keepalive.shutdown()
                self._log("lease returned")
            if self._state_call is not None:
                self._state_call.cancel()
            for thread in self._threads:
                thread.join(timeout=1.0)
            if robot is not None and robot._time_sync_thread is not None:
                robot.time_sync.stop()


# ----------------------------------------------------------------------------- the loop
