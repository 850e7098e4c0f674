"""A fake Spot: a real gRPC server (TLS, bosdyn-api services) on 127.0.0.1 for testing jacta-deploy-spot.

    python -m jacta_rl.deploy.testing --port 50051 --cert-dir /tmp/fake_spot     # serves until Ctrl-C

The deployment tests (tests/rl/deploy/) and benchmarks/measure_deploy_stops.py use it; it needs the ``spot``
extra (bosdyn-api, grpcio, cryptography).

It serves what bosdyn-client's ``Robot`` and ``jacta_rl.deploy`` call: robot id, auth, directory, time
sync (the robot clock runs ``clock_skew_s`` ahead of the host's), lease, E-stop status, power,
robot state (unary and stream), robot command (stand, sit, safe power off, joint-control
activation, arm joint moves, gripper) and the joint-control command stream. Its 19 joints follow
each message's position reference with a first-order lag while the message's ``end_time`` (robot
time) lies ahead; past it the joints freeze (a stalled stream stops the robot). It records every
stream message with its arrival time, every command, and login / lease / power / E-stop events, and
can be E-stopped, shut down or have its lease taken by another client mid-run (the lease it held is then
older: RetainLease says so and ReturnLease refuses it), or made to fail returning the lease. The TLS
certificate for ``*.spot.robot`` and its CA are generated at start (``cryptography``); clients load the CA
with ``Sdk.load_robot_cert``.
"""

from __future__ import annotations

import argparse
import datetime
import threading
import time
from concurrent import futures
from dataclasses import dataclass, field
from pathlib import Path

import grpc
import numpy as np
from bosdyn.api import (
    auth_pb2,
    auth_service_pb2_grpc,
    basic_command_pb2,
    directory_pb2,
    directory_service_pb2_grpc,
    estop_pb2,
    estop_service_pb2_grpc,
    header_pb2,
    lease_pb2,
    lease_service_pb2_grpc,
    power_pb2,
    power_service_pb2_grpc,
    robot_command_pb2,
    robot_command_service_pb2_grpc,
    robot_id_pb2,
    robot_id_service_pb2_grpc,
    robot_state_pb2,
    robot_state_service_pb2_grpc,
    time_sync_pb2,
    time_sync_service_pb2_grpc,
)
from google.protobuf import timestamp_pb2

JOINTS = (
    *(f"{leg}.{j}" for leg in ("fl", "fr", "hl", "hr") for j in ("hx", "hy", "kn")),
    *(f"arm0.{j}" for j in ("sh0", "sh1", "el0", "el1", "wr0", "wr1", "f1x")),
)
STAND = np.array([0.0, 0.9, -1.6] * 4 + [0.0, -3.1, 3.1, 0.0, 0.0, 0.0, 0.0])
"""Joint positions of the standing robot with its arm stowed, rad."""
SIT = np.array([0.0, 1.2, -2.6] * 4 + [0.0, -3.1, 3.1, 0.0, 0.0, 0.0, 0.0])

SERVICES = {
    "robot-id": "bosdyn.api.RobotIdService",
    "auth": "bosdyn.api.AuthService",
    "directory": "bosdyn.api.DirectoryService",
    "time-sync": "bosdyn.api.TimeSyncService",
    "lease": "bosdyn.api.LeaseService",
    "estop": "bosdyn.api.EstopService",
    "power": "bosdyn.api.PowerService",
    "robot-state": "bosdyn.api.RobotStateService",
    "robot-state-streaming": "bosdyn.api.RobotStateStreamingService",
    "robot-command": "bosdyn.api.RobotCommandService",
    "robot-command-streaming": "bosdyn.api.RobotCommandStreamingService",
}


def make_certificates(folder: Path) -> tuple[Path, bytes, bytes]:
    """A CA and a server certificate for ``*.spot.robot`` signed by it: (ca.pem path, key PEM, cert PEM).

    Written to ``folder`` (ca.pem, server.key, server.pem) and reused from there when present, so
    fakes sharing a folder share one CA."""
    folder.mkdir(parents=True, exist_ok=True)
    ca_path, key_path, cert_path = folder / "ca.pem", folder / "server.key", folder / "server.pem"
    if ca_path.is_file() and key_path.is_file() and cert_path.is_file():
        return ca_path, key_path.read_bytes(), cert_path.read_bytes()
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import NameOID

    now = datetime.datetime.now(datetime.UTC)

    def name(common: str) -> x509.Name:
        return x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, common)])

    ca_key, key = ec.generate_private_key(ec.SECP256R1()), ec.generate_private_key(ec.SECP256R1())
    ca = (
        x509.CertificateBuilder()
        .subject_name(name("fake-spot-ca"))
        .issuer_name(name("fake-spot-ca"))
        .public_key(ca_key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - datetime.timedelta(hours=1))
        .not_valid_after(now + datetime.timedelta(days=2))
        .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
        .sign(ca_key, hashes.SHA256())
    )
    cert = (
        x509.CertificateBuilder()
        .subject_name(name("api.spot.robot"))
        .issuer_name(ca.subject)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - datetime.timedelta(hours=1))
        .not_valid_after(now + datetime.timedelta(days=2))
        .add_extension(x509.SubjectAlternativeName([x509.DNSName("*.spot.robot")]), critical=False)
        .sign(ca_key, hashes.SHA256())
    )
    key_pem = key.private_bytes(
        serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8, serialization.NoEncryption()
    )
    cert_pem = cert.public_bytes(serialization.Encoding.PEM)
    key_path.write_bytes(key_pem)
    cert_path.write_bytes(cert_pem)
    ca_path.write_bytes(ca.public_bytes(serialization.Encoding.PEM))
    return ca_path, key_pem, cert_pem


@dataclass
class StreamMessage:
    """One joint-control stream message as the fake received it."""

    received: float
    """Host time.time() at arrival, s."""
    request: robot_command_pb2.JointControlStreamRequest


@dataclass
class FakeSpotState:
    """Everything the fake knows and recorded; guarded by ``lock``."""

    q: np.ndarray = field(default_factory=lambda: SIT.copy())
    qd: np.ndarray = field(default_factory=lambda: np.zeros(len(JOINTS)))
    powered: bool = False
    estopped: bool = False
    joint_control: bool = False
    """Joint control was activated by a RobotCommand joint_request (and not ended)."""
    reference: np.ndarray | None = None
    """Joint position reference of the last stream message, rad (None once expired)."""
    reference_end: float = 0.0
    """Robot time after which the reference expires, s."""
    arm_trajectory: list[tuple[float, np.ndarray]] = field(default_factory=list)
    """(robot time, 6 arm positions) of the active ArmJointMoveCommand."""
    lease_holder: str | None = None
    messages: list[StreamMessage] = field(default_factory=list)
    commands: list[tuple[float, robot_command_pb2.RobotCommand]] = field(default_factory=list)
    events: list[tuple[float, str]] = field(default_factory=list)
    """(host time, event): login, lease acquired/returned/return failed, power on/off, stand, sit, joint control,
    estop, expired."""
    stream_errors: list[str] = field(default_factory=list)


class FakeSpot:
    """The fake robot. ``start()`` serves on 127.0.0.1:``port`` (0: a free one); ``estop()``,
    ``shutdown()`` end a run from the robot's side.

    Args:
        username, password: accepted credentials.
        arm: 19 joints (with arm) or 12.
        estop_endpoint: report a registered E-stop endpoint.
        clock_skew_s: robot clock minus host clock, s.
        state_rate_hz: rate of the robot state stream and of the joint model.
        lag_s: time constant of the joints' first-order tracking of the reference, s.
        fail_lease_return: answer ReturnLease with gRPC UNAVAILABLE (the lease stays taken).
        fail_power_on: answer a motor power-on request with STATUS_FAULTED (the motors stay off).
        stream_hiccup: (n, s): after every n-th joint-control message, read none for s seconds (a busy machine's
            gRPC thread), so the messages queued meanwhile arrive together; (0, 0.0): read each at once.
    """

    def __init__(
        self,
        cert_dir: Path,
        *,
        port: int = 0,
        username: str = "user",
        password: str = "password",
        arm: bool = True,
        estop_endpoint: bool = True,
        clock_skew_s: float = 2.5,
        state_rate_hz: float = 200.0,
        lag_s: float = 0.03,
        fail_lease_return: bool = False,
        fail_power_on: bool = False,
        stream_hiccup: tuple[int, float] = (0, 0.0),
    ):
        self.ca_path, key, cert = make_certificates(Path(cert_dir))
        self.username, self.password = username, password
        self.n = 19 if arm else 12
        self.estop_endpoint, self.skew, self.rate, self.lag = estop_endpoint, clock_skew_s, state_rate_hz, lag_s
        self.fail_lease_return, self.fail_power_on = fail_lease_return, fail_power_on
        self.stream_hiccup = stream_hiccup
        self.state = FakeSpotState()
        self.lock = threading.Lock()
        self._done = threading.Event()
        self._server = grpc.server(futures.ThreadPoolExecutor(max_workers=16))
        for add, servicer in (
            (robot_id_service_pb2_grpc.add_RobotIdServiceServicer_to_server, _RobotId(self)),
            (auth_service_pb2_grpc.add_AuthServiceServicer_to_server, _Auth(self)),
            (directory_service_pb2_grpc.add_DirectoryServiceServicer_to_server, _Directory(self)),
            (time_sync_service_pb2_grpc.add_TimeSyncServiceServicer_to_server, _TimeSync(self)),
            (lease_service_pb2_grpc.add_LeaseServiceServicer_to_server, _Lease(self)),
            (estop_service_pb2_grpc.add_EstopServiceServicer_to_server, _Estop(self)),
            (power_service_pb2_grpc.add_PowerServiceServicer_to_server, _Power(self)),
            (robot_state_service_pb2_grpc.add_RobotStateServiceServicer_to_server, _RobotState(self)),
            (robot_state_service_pb2_grpc.add_RobotStateStreamingServiceServicer_to_server, _StateStream(self)),
            (robot_command_service_pb2_grpc.add_RobotCommandServiceServicer_to_server, _RobotCommand(self)),
            (robot_command_service_pb2_grpc.add_RobotCommandStreamingServiceServicer_to_server, _CommandStream(self)),
        ):
            add(servicer, self._server)
        creds = grpc.ssl_server_credentials([(key, cert)])
        self.port = self._server.add_secure_port(f"127.0.0.1:{port}", creds)
        self._joints = threading.Thread(target=self._integrate, daemon=True)

    # ------------------------------------------------------------------------- control
    def start(self) -> FakeSpot:
        self._server.start()
        self._joints.start()
        return self

    def shutdown(self) -> None:
        """Stop serving at once (a network loss, as the client sees it)."""
        self.event("shutdown")
        self._done.set()
        self._server.stop(grace=0)

    def estop(self) -> None:
        """Cut motor power as an E-stop does; an open command stream is ended."""
        with self.lock:
            self.state.estopped, self.state.powered, self.state.joint_control = True, False, False
            self.state.reference = None
        self.event("estop")

    def take_lease(self, client: str = "tablet") -> None:
        """Another client takes the body lease (as a tablet's TakeLease does): the tool's lease is lost."""
        with self.lock:
            self.state.lease_holder = client
        self.event("lease taken")

    def robot_time(self) -> float:
        return time.time() + self.skew

    def event(self, what: str) -> None:
        with self.lock:
            self.state.events.append((time.time(), what))

    def events(self) -> list[str]:
        with self.lock:
            return [e for _, e in self.state.events]

    def event_time(self, what: str) -> float:
        """Host time of the first event ``what``."""
        with self.lock:
            return next(t for t, e in self.state.events if e == what)

    # ------------------------------------------------------------------------- joint model
    def _integrate(self) -> None:
        """Joints follow the live reference with a first-order lag; an expired reference freezes them."""
        period, n = 1.0 / self.rate, self.n
        alpha = 1.0 - np.exp(-period / self.lag)
        while not self._done.wait(period):
            now = self.robot_time()
            with self.lock:
                s = self.state
                previous = s.q.copy()
                if s.powered and s.arm_trajectory:
                    times = [t for t, _ in s.arm_trajectory]
                    arm = np.array([p for _, p in s.arm_trajectory])
                    target = [np.interp(now, times, arm[:, i]) for i in range(6)]
                    s.q[12:18] += alpha * (np.array(target) - s.q[12:18])
                elif s.powered and s.joint_control and s.reference is not None:
                    if now <= s.reference_end:
                        s.q[:n] += alpha * (s.reference[:n] - s.q[:n])
                    else:
                        s.events.append((time.time(), "expired"))
                        s.reference = None
                s.qd = (s.q - previous) / period

    def joint_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        with self.lock:
            return self.state.q[: self.n].copy(), self.state.qd[: self.n].copy()

    def set_pose(self, pose: np.ndarray) -> None:
        with self.lock:
            self.state.q = pose.copy()
            self.state.qd = np.zeros(len(JOINTS))


# ----------------------------------------------------------------------------- helpers
def _stamp(message: timestamp_pb2.Timestamp, seconds: float) -> None:
    message.FromNanoseconds(int(seconds * 1e9))


def _header(fake: FakeSpot, request, response, code: int = header_pb2.CommonError.CODE_OK):
    """Fill ``response.header`` as a robot does (request echo, robot-time stamps, error code)."""
    response.header.request_header.CopyFrom(request.header)
    _stamp(response.header.request_received_timestamp, fake.robot_time())
    _stamp(response.header.response_timestamp, fake.robot_time())
    response.header.error.code = code
    return response


class _Service:
    """A servicer of the fake robot: every one reads and changes the same ``FakeSpot``."""

    def __init__(self, fake: FakeSpot):
        self.fake = fake


class _RobotId(_Service, robot_id_service_pb2_grpc.RobotIdServiceServicer):
    def GetRobotId(self, request, context):
        response = robot_id_pb2.RobotIdResponse()
        response.robot_id.serial_number = "fake-spot-0001"
        response.robot_id.species = "spot"
        response.robot_id.nickname = "fake"
        return _header(self.fake, request, response)


class _Auth(_Service, auth_service_pb2_grpc.AuthServiceServicer):
    def GetAuthToken(self, request, context):
        response = auth_pb2.GetAuthTokenResponse()
        self.fake.event("login")
        if request.username == self.fake.username and request.password == self.fake.password:
            response.status, response.token = auth_pb2.GetAuthTokenResponse.STATUS_OK, "fake-token"
        else:
            response.status = auth_pb2.GetAuthTokenResponse.STATUS_INVALID_LOGIN
        return _header(self.fake, request, response)


class _Directory(_Service, directory_service_pb2_grpc.DirectoryServiceServicer):
    @staticmethod
    def _entry(name: str) -> directory_pb2.ServiceEntry:
        return directory_pb2.ServiceEntry(name=name, type=SERVICES[name], authority="api.spot.robot")

    def ListServiceEntries(self, request, context):
        response = directory_pb2.ListServiceEntriesResponse()
        response.service_entries.extend(self._entry(n) for n in SERVICES)
        return _header(self.fake, request, response)

    def GetServiceEntry(self, request, context):
        response = directory_pb2.GetServiceEntryResponse()
        if request.service_name in SERVICES:
            response.status = directory_pb2.GetServiceEntryResponse.STATUS_OK
            response.service_entry.CopyFrom(self._entry(request.service_name))
        else:
            response.status = directory_pb2.GetServiceEntryResponse.STATUS_NONEXISTENT_SERVICE
        return _header(self.fake, request, response)


class _TimeSync(_Service, time_sync_service_pb2_grpc.TimeSyncServiceServicer):
    def TimeSyncUpdate(self, request, context):
        response = time_sync_pb2.TimeSyncUpdateResponse(clock_identifier="fake-clock")
        if request.HasField("previous_round_trip"):
            response.state.status = time_sync_pb2.TimeSyncState.STATUS_OK
            response.state.best_estimate.clock_skew.FromNanoseconds(int(self.fake.skew * 1e9))
            response.state.best_estimate.round_trip_time.FromNanoseconds(100_000)
        else:
            response.state.status = time_sync_pb2.TimeSyncState.STATUS_MORE_SAMPLES_NEEDED
        return _header(self.fake, request, response)


class _Lease(_Service, lease_service_pb2_grpc.LeaseServiceServicer):
    def _lease(self) -> lease_pb2.Lease:
        return lease_pb2.Lease(resource="body", epoch="fake-epoch", sequence=[1])

    def AcquireLease(self, request, context):
        response = lease_pb2.AcquireLeaseResponse()
        with self.fake.lock:
            holder = self.fake.state.lease_holder
            if holder is None:
                self.fake.state.lease_holder = request.header.client_name
        if holder is not None:
            response.status = lease_pb2.AcquireLeaseResponse.STATUS_RESOURCE_ALREADY_CLAIMED
        else:
            response.status = lease_pb2.AcquireLeaseResponse.STATUS_OK
            response.lease.CopyFrom(self._lease())
            response.lease_owner.client_name = request.header.client_name
            self.fake.event("lease acquired")
        return _header(self.fake, request, response)

    def TakeLease(self, request, context):
        with self.fake.lock:
            self.fake.state.lease_holder = request.header.client_name
        response = lease_pb2.TakeLeaseResponse(status=lease_pb2.TakeLeaseResponse.STATUS_OK)
        response.lease.CopyFrom(self._lease())
        self.fake.event("lease acquired")
        return _header(self.fake, request, response)

    def ReturnLease(self, request, context):
        if self.fake.fail_lease_return:
            self.fake.event("lease return failed")
            context.abort(grpc.StatusCode.UNAVAILABLE, "lease service unavailable")
        with self.fake.lock:
            holds = self.fake.state.lease_holder == request.header.client_name
            if holds:
                self.fake.state.lease_holder = None
        if not holds:  # another client took it: the robot refuses the return of a lease that is no longer active
            self.fake.event("lease return refused")
            response = lease_pb2.ReturnLeaseResponse(status=lease_pb2.ReturnLeaseResponse.STATUS_NOT_ACTIVE_LEASE)
            return _header(self.fake, request, response)
        self.fake.event("lease returned")
        response = lease_pb2.ReturnLeaseResponse(status=lease_pb2.ReturnLeaseResponse.STATUS_OK)
        return _header(self.fake, request, response)

    def RetainLease(self, request, context):
        response = lease_pb2.RetainLeaseResponse()
        with self.fake.lock:
            holds = self.fake.state.lease_holder == request.header.client_name
        # a client whose lease another one took retains an older lease
        response.lease_use_result.status = (
            lease_pb2.LeaseUseResult.STATUS_OK if holds else lease_pb2.LeaseUseResult.STATUS_OLDER
        )
        return _header(self.fake, request, response)

    def ListLeases(self, request, context):
        return _header(self.fake, request, lease_pb2.ListLeasesResponse())


class _Estop(_Service, estop_service_pb2_grpc.EstopServiceServicer):
    def GetEstopSystemStatus(self, request, context):
        response = estop_pb2.GetEstopSystemStatusResponse()
        with self.fake.lock:
            stopped = self.fake.state.estopped
        response.status.stop_level = estop_pb2.ESTOP_LEVEL_CUT if stopped else estop_pb2.ESTOP_LEVEL_NONE
        if self.fake.estop_endpoint:
            endpoint = response.status.endpoints.add()
            endpoint.endpoint.role = "PDB_rooted"
            endpoint.endpoint.name = "fake-estop"
            endpoint.stop_level = response.status.stop_level
        return _header(self.fake, request, response)


class _Power(_Service, power_service_pb2_grpc.PowerServiceServicer):
    def PowerCommand(self, request, context):
        response = power_pb2.PowerCommandResponse(power_command_id=1)
        with self.fake.lock:
            turn_on = request.request == power_pb2.PowerCommandRequest.REQUEST_ON_MOTORS
            if self.fake.state.estopped:
                response.status = power_pb2.STATUS_ESTOPPED
            elif turn_on and self.fake.fail_power_on:
                response.status = power_pb2.STATUS_FAULTED
            else:
                self.fake.state.powered = turn_on
                response.status = power_pb2.STATUS_SUCCESS
        if response.status == power_pb2.STATUS_SUCCESS:
            self.fake.event("power on" if self.fake.state.powered else "power off")
        elif response.status == power_pb2.STATUS_FAULTED:
            self.fake.event("power on failed")
        response.lease_use_result.status = lease_pb2.LeaseUseResult.STATUS_OK
        return _header(self.fake, request, response)

    def PowerCommandFeedback(self, request, context):
        response = power_pb2.PowerCommandFeedbackResponse(status=power_pb2.STATUS_SUCCESS)
        return _header(self.fake, request, response)


class _RobotState(_Service, robot_state_service_pb2_grpc.RobotStateServiceServicer):
    def GetRobotState(self, request, context):
        response = robot_state_pb2.RobotStateResponse()
        q, qd = self.fake.joint_arrays()
        with self.fake.lock:
            powered = self.fake.state.powered
        state = response.robot_state
        state.power_state.motor_power_state = (
            robot_state_pb2.PowerState.STATE_ON if powered else robot_state_pb2.PowerState.STATE_OFF
        )
        for i in range(self.fake.n):
            joint = state.kinematic_state.joint_states.add(name=JOINTS[i])
            joint.position.value, joint.velocity.value, joint.load.value = q[i], qd[i], 0.0
        return _header(self.fake, request, response)


class _StateStream(_Service, robot_state_service_pb2_grpc.RobotStateStreamingServiceServicer):
    def GetRobotStateStream(self, request, context):
        period = 1.0 / self.fake.rate
        while context.is_active() and not self.fake._done.is_set():
            q, qd = self.fake.joint_arrays()
            response = robot_state_pb2.RobotStateStreamResponse()
            _stamp(response.joint_states.acquisition_timestamp, self.fake.robot_time())
            response.joint_states.position.extend(q.tolist())
            response.joint_states.velocity.extend(qd.tolist())
            response.joint_states.load.extend([1.0] * self.fake.n)
            with self.fake.lock:
                if self.fake.state.messages:
                    key = self.fake.state.messages[-1].request.joint_command.user_command_key
                    response.last_command.user_command_key = key
            yield _header(self.fake, request, response)
            time.sleep(period)


class _RobotCommand(_Service, robot_command_service_pb2_grpc.RobotCommandServiceServicer):
    def __init__(self, fake: FakeSpot):
        super().__init__(fake)
        self.kinds: dict[int, str] = {}

    def RobotCommand(self, request, context):
        fake, command = self.fake, request.command
        response = robot_command_pb2.RobotCommandResponse()
        with fake.lock:
            fake.state.commands.append((time.time(), command))
            powered = fake.state.powered
        if not powered:
            response.status = robot_command_pb2.RobotCommandResponse.STATUS_NOT_POWERED_ON
            return _header(fake, request, response)
        kind = self._apply(command)
        response.status = robot_command_pb2.RobotCommandResponse.STATUS_OK
        response.robot_command_id = len(self.kinds) + 1
        self.kinds[response.robot_command_id] = kind
        fake.event(kind)
        return _header(fake, request, response)

    def _apply(self, command: robot_command_pb2.RobotCommand) -> str:
        s, fake = self.fake.state, self.fake
        with fake.lock:
            if command.full_body_command.HasField("joint_request"):
                s.joint_control = True
                return "joint control"
            s.joint_control, s.reference = False, None
            if command.full_body_command.HasField("safe_power_off_request"):
                s.q[:12], s.powered = SIT[:12], False
                return "safe power off"
            sync = command.synchronized_command
            if sync.mobility_command.HasField("stand_request"):
                s.q[:12] = STAND[:12]
                return "stand"
            if sync.mobility_command.HasField("sit_request"):
                s.q[:12] = SIT[:12]
                return "sit"
            if sync.arm_command.HasField("arm_joint_move_command"):
                trajectory = sync.arm_command.arm_joint_move_command.trajectory
                start = fake.robot_time()
                points = [(start, s.q[12:18].copy())]
                for p in trajectory.points:
                    pos = p.position
                    values = [pos.sh0.value, pos.sh1.value, pos.el0.value, pos.el1.value, pos.wr0.value, pos.wr1.value]
                    points.append((start + p.time_since_reference.ToNanoseconds() * 1e-9, np.array(values)))
                s.arm_trajectory = points
                return "arm joint move"
            return "other"

    def RobotCommandFeedback(self, request, context):
        response = robot_command_pb2.RobotCommandFeedbackResponse()
        kind = self.kinds.get(request.robot_command_id, "other")
        processing = basic_command_pb2.RobotCommandFeedbackStatus.STATUS_PROCESSING
        mobility = response.feedback.synchronized_feedback.mobility_command_feedback
        mobility.status = processing
        if kind == "stand":
            mobility.stand_feedback.status = basic_command_pb2.StandCommand.Feedback.STATUS_IS_STANDING
        elif kind == "sit":
            mobility.sit_feedback.status = basic_command_pb2.SitCommand.Feedback.STATUS_IS_SITTING
        return _header(self.fake, request, response)

    def ClearBehaviorFault(self, request, context):
        response = robot_command_pb2.ClearBehaviorFaultResponse(
            status=robot_command_pb2.ClearBehaviorFaultResponse.STATUS_CLEARED
        )
        return _header(self.fake, request, response)


class _CommandStream(_Service, robot_command_service_pb2_grpc.RobotCommandStreamingServiceServicer):
    """Validates each message as the robot does and applies it; ends the stream on an E-stop."""

    def JointControlStream(self, request_iterator, context):
        fake = self.fake
        response = robot_command_pb2.JointControlStreamResponse()
        status = robot_command_pb2.JointControlStreamResponse
        first = True
        for request in request_iterator:
            received = time.time()
            cmd = request.joint_command
            with fake.lock:
                fake.state.messages.append(StreamMessage(received, request))
                estopped = fake.state.estopped
            end = cmd.end_time.ToNanoseconds() * 1e-9
            error = None
            if estopped:
                response.status, response.message = status.STATUS_INACTIVE, "robot is E-stopped"
                break
            if len(cmd.position) != fake.n or len(cmd.velocity) != fake.n or len(cmd.load) != fake.n:
                error = status.STATUS_INVALID_REQUEST, f"need {fake.n} positions, velocities and loads"
            elif first and (len(cmd.gains.k_q_p) != fake.n or len(cmd.gains.k_qd_p) != fake.n):
                error = status.STATUS_INVALID_REQUEST, "gains are required on the first message"
            elif end <= fake.robot_time():
                error = status.STATUS_EXPIRED, "end_time has passed"
            elif end > fake.robot_time() + 5.0:
                error = status.STATUS_TOO_DISTANT, "end_time is more than 5 s ahead"
            if error is not None:
                response.status, response.message = error
                with fake.lock:
                    fake.state.stream_errors.append(error[1])
                return _header(fake, request, response)
            first = False
            with fake.lock:
                reference = fake.state.q.copy()
                reference[: fake.n] = np.array(cmd.position)
                fake.state.reference, fake.state.reference_end = reference, end
                count = len(fake.state.messages)
            every, pause = fake.stream_hiccup
            if every and count % every == 0:
                time.sleep(pause)
        else:
            response.status = status.STATUS_OK
        fake.event("stream ended")
        return _header(fake, robot_command_pb2.JointControlStreamRequest(), response)


def main() -> None:
    p = argparse.ArgumentParser(description="Serve a fake Spot on 127.0.0.1 until Ctrl-C.")
    p.add_argument("--port", type=int, default=50051)
    p.add_argument("--cert-dir", type=Path, default=Path("/tmp/fake_spot"), help="where ca.pem is written")
    p.add_argument("--no-arm", action="store_true", help="a 12-joint Spot without arm")
    args = p.parse_args()
    fake = FakeSpot(args.cert_dir, port=args.port, arm=not args.no_arm).start()
    fake.set_pose(STAND)
    print(
        f"fake Spot on 127.0.0.1:{fake.port}; CA {fake.ca_path}; credentials user / password; Ctrl-C stops", flush=True
    )
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        fake.shutdown()


if __name__ == "__main__":
    main()
