"""One Spot through bosdyn-client 5.x: checks, lease, power and posture, then joint streaming or arm
trajectories, always ending in a safe state with the lease returned."""

from __future__ import annotations

import contextlib
import getpass
import os
import queue
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from jacta_rl.deploy.deployment import SPOT_JOINTS, Deployment, Robot
from jacta_rl.deploy.errors import DeployError, Stop
from jacta_rl.deploy.guard import CommandGuard, command_range
from jacta_rl.deploy.schedule import Schedule, Setpoint
from jacta_rl.deploy.settings import Safety
from jacta_rl.deploy.twin import JointState

LEASE_CHECK_S = 0.5
"""Period of the lease keep-alive's RetainLease, s: a lease that another client took (or a retain that fails) is
seen within this and stops the run."""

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
    """BOSDYN_CLIENT_USERNAME / BOSDYN_CLIENT_PASSWORD from the environment, else asked for on the terminal.

    Raises ``DeployError`` when one is missing and there is no terminal to ask on.
    """
    username = os.environ.get("BOSDYN_CLIENT_USERNAME")
    password = os.environ.get("BOSDYN_CLIENT_PASSWORD")
    if not (username and password) and not sys.stdin.isatty():
        raise DeployError(
            "no terminal to ask for the robot's credentials: set BOSDYN_CLIENT_USERNAME and BOSDYN_CLIENT_PASSWORD"
        )
    return username or input("Spot username: "), password or getpass.getpass("Spot password: ")


def describe_rpc_error(err: Exception) -> str:
    """One line for a bosdyn-client error: its class and, for a failed RPC, gRPC's own detail."""
    detail = getattr(getattr(err, "error", None) or err, "details", None)  # bosdyn wraps gRPC's error
    text = detail() if callable(detail) else str(err)
    return f"{type(err).__name__}: {' '.join(str(text).split())}"


@contextlib.contextmanager
def robot_step(address: str, what: str) -> Iterator[None]:
    """Turn bosdyn-client's errors of one step (login, time sync, lease, ...) into a one-line ``DeployError``
    naming the robot, the step and the likely cause."""
    from bosdyn.client.auth import InvalidLoginError
    from bosdyn.client.exceptions import Error, RpcError

    try:
        yield
    except InvalidLoginError as err:
        raise DeployError(
            f"{address}: login refused: wrong username or password (BOSDYN_CLIENT_USERNAME / BOSDYN_CLIENT_PASSWORD)"
        ) from err
    except RpcError as err:
        cause = describe_rpc_error(err)
        if "handshake" in cause.lower() or "certificate" in cause.lower():
            raise DeployError(
                f"{address}: {what}: TLS handshake failed, the robot's certificate is not signed by the CA of "
                f"--robot-cert (or bosdyn's own): {cause}"
            ) from err
        raise DeployError(f"{address}: {what}: cannot reach the robot (address, port, network?): {cause}") from err
    except Error as err:
        raise DeployError(f"{address}: {what} refused: {describe_rpc_error(err)}") from err


class SpotLink:
    """One Spot through bosdyn-client: checks, lease, power, posture, then joint streaming or arm
    trajectories; ``close`` always ends the stream, brings the robot to a safe state, returns the lease
    and records in ``outcome`` which of these the robot confirmed.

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
        self.address = f"{robot.hostname}:{robot.port or connection.port}"
        self.joints = dep.joints_of(index)
        self.events: list[str] = []
        """What the link did and the robot confirmed, in order (connect, lease, power, ..., lease returned)."""
        self.outcome: dict = {
            "commands_sent": 0,
            "stream": "not started",
            "power": "not powered on by this tool",
            "lease": "not taken",
        }
        """How the run ended on this robot, as the robot reported it (see ``safe``)."""
        self._failure: str | None = None
        self._closing = threading.Event()
        self._latest: JointState | None = None
        self._state_lock = threading.Lock()
        self._queue: queue.Queue = queue.Queue()
        self._threads: list[threading.Thread] = []
        self._keepalive = None
        self._stream_thread: threading.Thread | None = None
        self._stream_end: str | None = None
        self._state_call = None
        self._sent = 0
        self.stream_closed_at: float | None = None
        """time.time() when this link ended its command stream."""

    # ------------------------------------------------------------------------- setup
    def connect(self) -> None:
        """Authenticate, time sync, E-stop checks and the joint check; takes nothing over yet.

        Raises ``DeployError`` naming the robot and the step that failed (login, certificate, network,
        E-stop, joints).
        """
        import bosdyn.client
        from bosdyn.api import estop_pb2
        from bosdyn.client.estop import EstopClient
        from bosdyn.client.robot_command import RobotCommandClient, RobotCommandStreamingClient
        from bosdyn.client.robot_state import RobotStateClient, RobotStateStreamingClient

        c, host = self.connection, self.address
        sdk = bosdyn.client.create_standard_sdk("jacta-deploy-spot")
        if c.cert is not None:
            if not c.cert.is_file():
                raise DeployError(f"--robot-cert {c.cert}: no such file")
            try:
                sdk.load_robot_cert(str(c.cert))
            except OSError as err:
                raise DeployError(f"--robot-cert {c.cert}: cannot read it: {err}") from err
        sdk.register_service_client(RobotCommandStreamingClient)
        sdk.register_service_client(RobotStateStreamingClient)
        self.robot = sdk.create_robot(self.spec.hostname)
        self.robot.update_secure_channel_port(self.spec.port or c.port)
        with robot_step(host, "login"):
            self.robot.authenticate(c.username, c.password, timeout=c.timeout_s)
        with robot_step(host, "time sync"):
            self.robot.time_sync.wait_for_sync(timeout_sec=c.timeout_s)
            self._log(f"connected to {self.robot.get_id().serial_number}, time synced")
        with robot_step(host, "E-stop status"):
            self.estop_client = self.robot.ensure_client(EstopClient.default_service_name)
            status = self.estop_client.get_status(timeout=c.timeout_s)
        if status.stop_level != estop_pb2.ESTOP_LEVEL_NONE:
            raise DeployError(f"{host} is E-stopped; release the E-stop first")
        if not status.endpoints:
            raise DeployError(f"{host} has no E-stop endpoint: start an E-stop client first")
        with robot_step(host, "robot state"):
            self.state_client = self.robot.ensure_client(RobotStateClient.default_service_name)
            self.command_client = self.robot.ensure_client(RobotCommandClient.default_service_name)
            joint_states = self.state_client.get_robot_state(timeout=c.timeout_s).kinematic_state.joint_states
        names = [j.name for j in joint_states]
        self.n_joints = len(names)
        if tuple(names) != SPOT_JOINTS[: len(names)] or len(names) not in (12, 19):
            raise DeployError(f"{host} reports joints {names}, not Spot's {SPOT_JOINTS[:12]} (+ arm)")
        missing = [SPOT_JOINTS[i] for i in self.dep.sdk_index[self.joints] if i >= self.n_joints]
        if missing:
            raise DeployError(f"checkpoint drives {missing}, which {host} does not have")
        if self.mode == "arm-trajectory" and not set(self.dep.sdk_index[self.joints]) <= set(range(12, 19)):
            raise DeployError("--mode arm-trajectory needs a task that drives only arm joints")
        self._log(f"joints match ({self.n_joints} joints)")

    def take_over(self) -> None:
        """Lease (kept alive), power on, posture, state feed, E-stop watch; joint mode starts its stream."""
        from bosdyn.client.lease import LeaseClient, LeaseKeepAlive
        from bosdyn.client.robot_command import blocking_sit, blocking_stand

        with robot_step(self.address, "lease"):
            self._lease_client = self.robot.ensure_client(LeaseClient.default_service_name)
            self._keepalive = LeaseKeepAlive(
                self._lease_client,
                must_acquire=True,
                return_at_exit=False,
                rpc_interval_seconds=LEASE_CHECK_S,
                on_failure_callback=self._lease_failed,
                warnings=False,  # the failure stops the run and is its stop_reason
            )
        self.outcome["lease"] = "held"
        self._log("lease acquired")
        with robot_step(self.address, "power on"):
            self.robot.power_on(timeout_sec=20)
        self.outcome["power"] = "on"
        self._log("powered on")
        with robot_step(self.address, self.posture):
            (blocking_stand if self.posture == "stand" else blocking_sit)(self.command_client, timeout_sec=10)
        self._log(f"posture {self.posture}")
        self._start_thread(self._watch_estop)
        self._start_thread(self._stream_state if self.mode == "joint-stream" else self._poll_state)
        deadline = time.perf_counter() + self.connection.timeout_s
        while self._latest is None and self._failure is None:
            if time.perf_counter() > deadline:
                raise DeployError(f"{self.address}: no joint state within {self.connection.timeout_s} s")
            time.sleep(0.005)

    def _start_thread(self, target) -> None:
        thread = threading.Thread(target=target, daemon=True)
        thread.start()
        self._threads.append(thread)

    def _log(self, event: str) -> None:
        self.events.append(event)
        print(f"[{self.spec.prefix or 'spot'}] {event}", flush=True)

    def _lease_failed(self, err: Exception) -> None:
        """The keep-alive's RetainLease failed: the lease was taken by another client (or the robot does not
        confirm it). bosdyn only logs this and retries, so the tool streamed on to the end and reported a
        completed run."""
        self._fail(f"lease lost: RetainLease failed: {describe_rpc_error(err)}")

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
            self._fail(f"robot state stream failed: {describe_rpc_error(err)}")

    def _poll_state(self) -> None:
        period = min(0.02, self.safety.state_timeout_s / 4)
        while not self._closing.is_set():
            try:
                joints = self.state_client.get_robot_state(timeout=self.safety.state_timeout_s).kinematic_state
            except Exception as err:
                self._fail(f"robot state request failed: {describe_rpc_error(err)}")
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
                self._fail(f"E-stop status unavailable: {describe_rpc_error(err)}")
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

    def command(self, setpoint: Setpoint, tick: int):
        """This tick's message (a ``JointControlStreamRequest``, an arm ``RobotCommand`` at a segment start,
        else None), checked by the guard. Raises ``UnsafeCommand`` instead of returning an unsafe one."""
        if tick == 0:
            state = self.state()
            self._hold, self._load0 = state.position.copy(), state.load.copy()
            self._guard = self._make_guard()
        if self.mode == "joint-stream":
            return self._joint_request(setpoint, tick)
        return self._arm_segment(tick) if tick in self._segment_starts() else None

    def send(self, command, tick: int) -> None:
        """Send what ``command`` built (joint mode: queue it on the stream, which opens at tick 0)."""
        if self.mode == "joint-stream":
            self._queue.put(command)
            if tick == 0:
                self._start_stream()
        elif command is not None:
            end = time.time() + command.duration_s + self.safety.command_horizon_s
            try:
                self.command_client.robot_command(command.command, end_time_secs=end, timeout=self.connection.timeout_s)
            except Exception as err:
                raise Stop(f"{self.address} refused an arm command: {describe_rpc_error(err)}") from err
            self.outcome["commands_sent"] += 1

    def _make_guard(self) -> CommandGuard:
        """The guard of this robot's messages: policy joints inside their command range and rate limit with
        at most the MJCF gains, every other joint held at its activation pose with the hold gains."""
        n, sdk = self.n_joints, self.dep.sdk_index[self.joints]
        start = self._hold[:n].astype(np.float64)
        lower, upper, speed = start.copy(), start.copy(), np.zeros(n)
        lower[sdk], upper[sdk] = command_range(self.dep, self.joints, start[sdk])
        speed[sdk] = self.safety.max_joint_speed
        kinds = [SPOT_JOINTS[i].rpartition(".")[2] for i in range(n)]
        kp, kd = np.array([HOLD_GAINS[k][0] for k in kinds]), np.array([HOLD_GAINS[k][1] for k in kinds])
        kp[sdk], kd[sdk] = self.dep.kp[self.joints], self.dep.kv[self.joints]
        if self.mode == "arm-trajectory":
            arm = slice(12, 19)
            lower, upper, speed, kp, kd, start = (a[arm] for a in (lower, upper, speed, kp, kd, start))
        names = SPOT_JOINTS[:n] if self.mode == "joint-stream" else SPOT_JOINTS[12:19]
        return CommandGuard(names, lower, upper, speed, kp, kd, start, self.safety)

    def _joint_request(self, setpoint: Setpoint, tick: int):
        from bosdyn.api import robot_command_pb2
        from bosdyn.util import set_timestamp_from_now

        n, s, sdk = self.n_joints, setpoint.gain_scale, self.dep.sdk_index[self.joints]
        position, load = self._hold[:n].copy(), self._load0[:n].copy()
        kp, kd = self._guard.full_kp.copy(), self._guard.full_kd.copy()
        position[sdk] = setpoint.positions[self.joints]
        load[sdk] = (1.0 - s) * load[sdk] + s * setpoint.load[self.joints]
        request = robot_command_pb2.JointControlStreamRequest()
        request.header.client_name = "jacta-deploy-spot"
        set_timestamp_from_now(request.header.request_timestamp)
        command = request.joint_command
        command.position.extend(position.tolist())
        command.velocity.extend([0.0] * n)
        command.load.extend(load.tolist())
        command.gains.k_q_p.extend((s * kp).tolist())
        command.gains.k_qd_p.extend((s * kd).tolist())
        now = time.time()
        end = now + self.safety.command_horizon_s
        command.end_time.CopyFrom(self.robot.time_sync.robot_timestamp_from_local_secs(end))
        command.velocity_safety_limit.value = self.safety.velocity_limit
        command.user_command_key = tick + 1
        robot_now = self.robot.time_sync.robot_timestamp_from_local_secs(now).ToNanoseconds() * 1e-9
        self._guard.check(  # what goes on the wire (float32), read back from the message
            np.array(command.position),
            1.0 / self.schedule.rate,
            kp=np.array(command.gains.k_q_p),
            kd=np.array(command.gains.k_qd_p),
            load=np.array(command.load),
            velocity=np.array(command.velocity),
            velocity_limit=command.velocity_safety_limit.value,
            ahead_s=command.end_time.ToNanoseconds() * 1e-9 - robot_now,
        )
        return request

    def _requests(self) -> Iterator:
        while True:
            request = self._queue.get()
            if request is None:
                return
            self._sent += 1
            yield request

    def _start_stream(self) -> None:
        from bosdyn.api import robot_command_pb2
        from bosdyn.client.robot_command import RobotCommandBuilder, RobotCommandStreamingClient

        client = self.robot.ensure_client(RobotCommandStreamingClient.default_service_name)
        status = robot_command_pb2.JointControlStreamResponse.Status

        def stream() -> None:
            try:
                response = client.send_joint_control_commands(self._requests())
                self._stream_end = f"ended: {status.Name(response.status)} {response.message}".strip()
                self._fail(f"robot closed the command stream: {response.message or status.Name(response.status)}")
            except Exception as err:
                self._stream_end = f"failed: {describe_rpc_error(err)}"
                self._fail(f"command stream failed: {describe_rpc_error(err)}")

        self._stream_thread = threading.Thread(target=stream, daemon=True)
        self._stream_thread.start()
        self.outcome["stream"] = "open"
        deadline = time.perf_counter() + self.connection.timeout_s
        while self._sent == 0 and self._failure is None and time.perf_counter() < deadline:
            time.sleep(0.001)
        with robot_step(self.address, "joint control activation"):
            self.command_client.robot_command(RobotCommandBuilder.joint_command(), timeout=self.connection.timeout_s)
        self._log("joint control active")

    def _segment_starts(self) -> set[int]:
        sch = self.schedule
        actions = range(sch.policy_start, sch.total - sch.n_hold, sch.ticks_per_action)
        return {0, sch.n_ramp, *actions, sch.total - sch.n_hold}

    def _arm_segment(self, tick: int) -> ArmSegment:
        """One ArmJointMoveCommand through this segment's setpoints (and the gripper's last one), checked."""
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
        self._check_arm(command, full[:, 6])
        return ArmSegment(command, times[-1])

    def _check_arm(self, command, gripper: np.ndarray) -> None:
        """The guard over the knots of an arm command as built (six arm joints; the gripper's knots)."""
        trajectory = command.synchronized_command.arm_command.arm_joint_move_command.trajectory
        previous = 0.0
        for point, f1x in zip(trajectory.points, gripper, strict=True):
            p = point.position
            at = point.time_since_reference.ToNanoseconds() * 1e-9
            q = [p.sh0.value, p.sh1.value, p.el0.value, p.el1.value, p.wr0.value, p.wr1.value, f1x]
            self._guard.check(np.array(q), at - previous, velocity_limit=trajectory.maximum_velocity.value)
            previous = at

    # ------------------------------------------------------------------------- stop
    def close(self) -> None:
        """End the stream, sit and power off safely (unless already off), return the lease. Never raises;
        ``outcome`` says what the robot confirmed."""
        self._closing.set()
        self._queue.put(None)
        outcome = self.outcome
        if self._stream_thread is not None:
            self._stream_thread.join(timeout=2.0)
            if self._stream_thread.is_alive():
                outcome["stream"] = "still open 2 s after its last message"
            else:
                outcome["stream"] = self._stream_end or "ended"
        if self.mode == "joint-stream":  # after the join: the stream thread may still be sending its last message
            outcome["commands_sent"] = self._sent
        self.stream_closed_at = time.time()
        self._log(f"command stream {outcome['stream']}")
        robot = getattr(self, "robot", None)
        if self._keepalive is not None:
            try:
                if robot.is_powered_on(timeout=self.connection.timeout_s):
                    robot.power_off(cut_immediately=False, timeout_sec=20)
                    outcome["power"] = "off (safe power off, robot reports motors off)"
                else:
                    outcome["power"] = "off (robot reports motors off)"
            except Exception as err:
                outcome["power"] = f"unknown: safe power off failed: {describe_rpc_error(err)}"
            self._log(f"power {outcome['power']}")
            self._keepalive.shutdown()
            try:
                lease = self._keepalive.lease_wallet.get_lease("body")
                self._lease_client.return_lease(lease, timeout=self.connection.timeout_s)
                outcome["lease"] = "returned"
            except Exception as err:
                outcome["lease"] = f"not returned: {describe_rpc_error(err)}"
            self._log(f"lease {outcome['lease']}")
        if self._state_call is not None:
            self._state_call.cancel()
        for thread in self._threads:
            thread.join(timeout=1.0)
        if robot is not None and robot._time_sync_thread is not None:
            robot.time_sync.stop()

    @property
    def taken_over(self) -> bool:
        """The lease was acquired: from here on ``close`` has something to undo and the run gets a report."""
        return self._keepalive is not None

    @property
    def delivered(self) -> bool:
        """The robot accepted every command: the joint stream ended with STATUS_OK (in arm mode a refused
        command stops the loop instead)."""
        return self.mode == "arm-trajectory" or self._stream_end == "ended: STATUS_OK"

    @property
    def safe(self) -> bool:
        """The robot confirmed the safe stop: stream ended (if one was opened), motors off, lease returned
        (True too when nothing was taken over)."""
        o = self.outcome
        if self._keepalive is None:
            return True
        stream_ok = self._stream_thread is None or not self._stream_thread.is_alive()
        return stream_ok and o["power"].startswith("off") and o["lease"] == "returned"


@dataclass(frozen=True)
class ArmSegment:
    """One checked ``ArmJointMoveCommand`` (RobotCommand proto) and how long its trajectory lasts, s."""

    command: object
    duration_s: float
