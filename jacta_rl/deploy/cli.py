"""Stream a trained jacta-train policy to Spot (bosdyn-client 5.x), or dry-run it on a MuJoCo twin.

    jacta-deploy-spot --checkpoint RUN_DIR                       # dry run on the twin
    jacta-deploy-spot --checkpoint RUN_DIR --hostname HOST --execute
    jacta-deploy-spot --checkpoint RUN_DIR --hostname spot1=H1 --hostname spot2=H2 --execute

(``python tools/deploy_spot.py`` is the same command.) One loop serves both: every ``1 / rate_hz`` s
it reads the joint states, at every action boundary (``action_time_step``, 0.4 s) evaluates
π(s, s_g) on the measured state and starts the simulator's first-order hold from the last setpoint
to ``clamp(q_measured + a α_max, ctrl range)``, and sends the hold's reference at this tick:
``setpoint + min(c / n, 1) (target - setpoint)`` for the c-th tick (c = 1..n) of the n = rate_hz ·
action_time_step ticks of the action, exactly the sampling of ``jacta_warp.sim``'s
``_foh_reference``. Velocity commands are zero, the gains are the MJCF position actuators' (kp, kv)
and the feed-forward load is the model's gravity compensation (``gravcomp`` bodies) at the
setpoint, so the robot's servo law k_q_p (q* - q) + k_qd_p (0 - q̇) + load is the twin's actuator law.

Robot path (``--execute``): authenticate (BOSDYN_CLIENT_USERNAME / BOSDYN_CLIENT_PASSWORD, else a
prompt on the terminal), time sync, refuse when E-stopped or no E-stop endpoint is registered, take
the body lease (kept alive, returned at exit), power on, stand or sit, start the robot state stream,
activate joint control and stream ``JointControlStreamRequest``s (positions, zero velocity, load,
gains, ``velocity_safety_limit`` and an ``end_time`` ``command_horizon_s`` ahead, so a stalled stream
stops the robot). ``--mode arm-trajectory`` drives arm-only tasks with one ``ArmJointMoveCommand``
per action instead (no joint-control licence needed).

Safety: every setting is checked finite and in range before anything is loaded or connected
(``jacta_rl.deploy.settings``). Commands are clamped to the model's joint ranges (less a margin),
policy targets to the ctrl ranges as in simulation; each message's position change is limited to
``max_joint_speed / rate_hz``; gains ramp in over ``gain_ramp_s`` while the feed-forward load blends
from the load measured at activation to the model's; the joints then move to the task's start pose
at ``move_speed``. Right before it is sent, every message is checked again as built (finite, inside
the joint limits, within the rate limit of the previous message, gains at most full; see
``jacta_rl.deploy.guard``): one that fails is withheld and the run stops. A watchdog, checked every
tick, stops the stream and brings the robot to a safe state (sit, safe power off, lease returned) on
stale or non-finite joint or object state, a non-finite action, a loop more than
``command_horizon_s`` behind (the robot has stopped itself by then), an E-stop, a closed stream or
Ctrl-C. The summary records what each robot confirmed of that stop. The tool refuses to start when
the checkpoint's metadata disagrees with the task files or its joints are not the robot's.

Exit codes: 0 the run completed and each robot confirmed its safe stop; 1 the watchdog stopped the
run or a robot did not confirm its safe stop (see summary.json); 2 the tool refused to start (one
line naming the cause); 130 interrupted before the control loop.

Joints are matched by name: the checkpoint's ``robot_joints`` are Spot's SDK joint names
(``fl.hx`` .. ``hr.kn``, ``arm0.sh0`` .. ``arm0.f1x``), prefixed ``<robot>/`` in multi-robot tasks;
each ``--hostname PREFIX=HOST[:PORT]`` serves the joints of that prefix. Joints of the robot that the
policy does not drive are held at their activation pose with the SDK example's gains and their
activation load as feed-forward.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from pathlib import Path
from typing import Literal

import torch

from jacta_rl.deploy.deployment import SPOT_JOINTS, Deployment, parse_hostname, prepare
from jacta_rl.deploy.errors import DeployError
from jacta_rl.deploy.loop import not_started, run
from jacta_rl.deploy.objects import UdpObjects
from jacta_rl.deploy.schedule import Schedule
from jacta_rl.deploy.settings import Safety, check_safety
from jacta_rl.deploy.spot_link import Connection, SpotLink, credentials
from jacta_rl.deploy.twin import Twin, TwinLink
from jacta_rl.policy import Policy, load_policy
from jacta_warp.files import write_json
from jacta_warp.interrupt import EXIT_INTERRUPTED, SafeStop, ignore_stop_signals

PROGRAM = "jacta-deploy-spot"
SAFE_STOP_NOTICE = (
    f"{PROGRAM}: stopping safely (command stream, sit, power off, lease) and writing the report; Ctrl-C and SIGTERM "
    "are ignored until it is written (the robot also stops by itself at its last command's end_time)"
)
"""Printed once when a stop signal comes while the robot is being stopped (``jacta_warp.interrupt.SafeStop``)."""


def auto_posture(dep: Deployment) -> Literal["stand", "sit"]:
    """``sit`` when the task starts with every driven knee folded beyond -2.2 rad (Spot sits near
    -2.6 rad and stands near -1.5 rad), else ``stand``; arm-only tasks stand."""
    knees = [i for i, j in enumerate(dep.sdk_index) if SPOT_JOINTS[j].endswith(".kn")]
    start = dep.task.start_qpos.numpy()[dep.task.robot_qpos.numpy()]
    return "sit" if knees and (start[knees] < -2.2).all() else "stand"


def _hostname(value: str):
    try:
        return parse_hostname(value)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from err


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        prog=PROGRAM, description=__doc__.split("\n\n")[0], formatter_class=argparse.RawTextHelpFormatter
    )
    p.add_argument("--checkpoint", required=True, type=Path, help="jacta-train run folder (or its checkpoint.pt)")
    p.add_argument(
        "--hostname",
        action="append",
        type=_hostname,
        default=[],
        help="robot address [PREFIX=]HOST[:PORT]; one per robot prefix of a multi-robot task (needed with --execute)",
    )
    p.add_argument(
        "--rate-hz",
        type=float,
        default=100.0,
        help="command stream rate, Hz (at most 333; the twin: 1 / its physics step)",
    )
    p.add_argument(
        "--object-source", default="sim", help="udp://HOST:PORT (motion-capture JSON packets) or sim (the twin)"
    )
    p.add_argument("--execute", action="store_true", help="drive the robot (default: dry run on the twin)")
    p.add_argument("--mode", choices=("joint-stream", "arm-trajectory"), default="joint-stream")
    p.add_argument("--posture", choices=("auto", "stand", "sit"), default="auto")
    p.add_argument("--actions", type=int, default=None, help="policy actions to run, >= 1 (default: the task horizon)")
    p.add_argument("--port", type=int, default=443, help="robot gRPC port")
    p.add_argument("--robot-cert", type=Path, default=None, help="CA certificate of the robot (default: bosdyn's)")
    p.add_argument("--out", type=Path, default=None, help="new report folder (default RUN_DIR/deploy/<mode>_<time>)")
    for f in dataclasses.fields(Safety):
        p.add_argument(f"--{f.name.replace('_', '-')}", type=float, default=f.default, dest=f.name)
    return p.parse_args(argv)


def check_arguments(args: argparse.Namespace) -> None:
    """Everything about the command line that can be checked without loading or connecting anything."""
    check_safety(Safety(**{f.name: getattr(args, f.name) for f in dataclasses.fields(Safety)}), args.rate_hz)
    if args.actions is not None and args.actions < 1:
        raise DeployError(f"--actions {args.actions}: give at least 1 action (or leave it out for the task horizon)")
    if not 1 <= args.port <= 65535:
        raise DeployError(f"--port {args.port} is not in 1..65535")
    if args.object_source != "sim":
        _, colon, port = args.object_source.removeprefix("udp://").rpartition(":")
        if not args.object_source.startswith("udp://") or not colon or not port.isdigit() or int(port) > 65535:
            raise DeployError(f"--object-source {args.object_source!r}: expected sim or udp://HOST:PORT")
    if args.execute:
        if not args.hostname:
            raise DeployError("--execute needs --hostname")
        try:
            import bosdyn.client  # noqa: F401 (the optional ``spot`` extra)
        except ImportError as err:
            raise DeployError("--execute needs bosdyn-client: pip install 'jacta-warp[spot]'") from err


def report_folder(args: argparse.Namespace, label: str) -> Path:
    """The report folder: ``--out`` or a new time-stamped one beside the checkpoint. Refused unless it
    is new (or empty) and can be created; nothing is created before the run ends."""
    run_dir = args.checkpoint if args.checkpoint.is_dir() else args.checkpoint.parent
    out = args.out or run_dir / "deploy" / f"{label}_{time.strftime('%Y%m%d_%H%M%S')}"
    if out.exists() and not (out.is_dir() and not any(out.iterdir())):
        raise DeployError(f"--out {out} already exists and is not an empty folder: give a new one")
    parent = next(p for p in out.absolute().parents if p.exists())
    if not (parent.is_dir() and os.access(parent, os.W_OK | os.X_OK)):
        raise DeployError(f"--out {out}: cannot create it, {parent} is not a writable folder")
    return out


def deploy(argv: list[str] | None = None) -> dict:
    """Run the command; returns the summary it writes to ``<out>/summary.json`` (written last).

    Raises ``DeployError`` (one line) when it refuses to start."""
    args = parse_args(argv)
    check_arguments(args)
    torch.set_num_threads(1)  # a 4 x 256 MLP: one thread is fastest, and the loop keeps its jitter low
    safety = Safety(**{f.name: getattr(args, f.name) for f in dataclasses.fields(Safety)})
    try:
        policy = load_policy(args.checkpoint)
    except ValueError as err:
        raise DeployError(f"--checkpoint: {err}") from err
    robots = [r.prefix for r in args.hostname] if args.execute else None
    dep = prepare(policy, robots, safety)
    schedule = Schedule(dep, args.rate_hz, safety, dep.task.horizon if args.actions is None else args.actions)
    twin = Twin(dep, args.rate_hz) if args.object_source == "sim" or not args.execute else None
    label = "execute" if args.execute else "dry_run"
    out = report_folder(args, label)
    links: list = []
    objects = twin
    # Ctrl-C or SIGTERM stops the take-over or the loop (also where the parent ignored SIGINT); from the safe stop on
    # none stops anything, so the robot is stopped safely and the report written whatever is pressed
    with SafeStop(notice=SAFE_STOP_NOTICE) as stop_signals:
        summary = _run(args, dep, schedule, safety, twin, objects, links, stop_signals)
        return _report(args, dep, policy, safety, summary, links, out)


def _run(
    args: argparse.Namespace,
    dep: Deployment,
    schedule: Schedule,
    safety: Safety,
    twin: Twin | None,
    objects: Twin | None,
    links: list,
    stop_signals: SafeStop,
) -> dict:
    """Connect, take over, run the loop and stop safely (``links`` fill in as they connect); the loop's summary."""
    if args.execute:
        user, password = credentials()
        connection = Connection(port=args.port, cert=args.robot_cert, username=user, password=password)
    try:
        if args.object_source != "sim":
            try:
                objects = UdpObjects(dep, args.object_source)
            except OSError as err:
                raise DeployError(f"--object-source {args.object_source}: cannot listen there: {err}") from err
        if args.execute:
            posture = auto_posture(dep) if args.posture == "auto" else args.posture
            for i, robot in enumerate(args.hostname):
                links.append(SpotLink(robot, dep, i, schedule, safety, connection, args.mode, posture))
                links[-1].connect()
            try:
                for link in links:
                    link.take_over()
            except (DeployError, KeyboardInterrupt) as err:
                if not any(link.taken_over for link in links):
                    raise  # nothing was taken over: a refusal (exit 2) or Ctrl-C before the loop (130)
                reason = "interrupted (Ctrl-C)" if isinstance(err, KeyboardInterrupt) else " ".join(str(err).split())
                summary = not_started(schedule, f"take-over failed: {reason}")  # the report says what was undone
            else:
                summary = run(dep, schedule, links, objects, safety, twin, twin_is_robot=False)
        else:
            links += [TwinLink(twin, dep, safety, i) for i in range(len(dep.robots))]
            summary = run(dep, schedule, links, objects, safety, twin, twin_is_robot=True)
    finally:
        stop_signals.shield()
        for link in links:
            if isinstance(link, SpotLink):
                link.close()
        if isinstance(objects, UdpObjects):
            objects.close()
    return summary


def _report(
    args: argparse.Namespace, dep: Deployment, policy: Policy, safety: Safety, summary: dict, links: list, out: Path
) -> dict:
    """Complete the loop's summary with what each robot confirmed, write the report folder (summary.json last)
    and print the status line; returns the summary."""
    label = "execute" if args.execute else "dry_run"
    robot_links = [link for link in links if isinstance(link, SpotLink)]
    undelivered = [link.address for link in robot_links if not link.delivered]
    if summary["completed"] and undelivered:
        summary["completed"] = summary["success"] = False
        summary["stop_reason"] = f"the command stream of {undelivered} did not end with STATUS_OK"
    summary.update(
        mode=label,
        task=dep.task.name,
        checkpoint=str(policy.path),
        robots=[dataclasses.asdict(r) for r in args.hostname],
        held_joints=[
            {
                "robot": r,
                "joints": [n for i, n in enumerate(SPOT_JOINTS) if i not in set(dep.sdk_index[dep.joints_of(k)])],
            }
            for k, r in enumerate(dep.robots)
        ],
        safety=dataclasses.asdict(safety),
        safe_stop={link.spec.prefix or "spot": link.outcome for link in robot_links},
        safe_stop_confirmed=all(link.safe for link in robot_links),
        events={link.spec.prefix or "spot": link.events for link in robot_links},
        stream_closed_at=[link.stream_closed_at for link in robot_links],
    )
    out.mkdir(parents=True, exist_ok=True)
    if not args.execute:
        names = policy.metadata["robot_joints"]
        stream = {
            prefix or "spot": {"joints": [names[j] for j in link.joints], "messages": link.record}
            for prefix, link in zip(dep.robots, links, strict=True)
        }
        write_json(out / "stream.json", stream)
    write_json(out / "summary.json", summary)  # last: the report is complete once it exists
    status = "completed" if summary["completed"] else f"stopped: {summary['stop_reason']}"
    unconfirmed = [f"{link.address} {link.outcome}" for link in robot_links if not link.safe]
    if unconfirmed:
        status += f"; SAFE STOP NOT CONFIRMED by {'; '.join(unconfirmed)}"
    print(
        f"{label} {status}; {summary['ticks_sent']} ticks sent at {args.rate_hz:g} Hz, {summary['actions']} actions, "
        f"success={summary['success']} (d/d0 = {summary['goal_distance_ratio']}), "
        f"lateness p99 {summary['tick_lateness_ms']['p99']:.2f} ms; report in {out}",
        flush=True,
    )
    return summary


def main(argv: list[str] | None = None) -> int:
    """``jacta-deploy-spot``: exit code 0 completed and safely stopped, 1 stopped or safe stop unconfirmed,
    2 refused to start (one line on stderr), 130 interrupted before the control loop."""
    os.environ.setdefault("GRPC_VERBOSITY", "ERROR")  # gRPC's core logs a failed TLS handshake at INFO otherwise
    try:
        summary = deploy(argv)
        code, line = (0 if summary["completed"] and summary["safe_stop_confirmed"] else 1), ""
    except DeployError as err:
        code, line = 2, f"{PROGRAM}: {' '.join(str(err).split())}"  # one line, whatever the cause said
    except KeyboardInterrupt:
        code, line = EXIT_INTERRUPTED, f"{PROGRAM}: interrupted before the control loop; nothing was written"
    if argv is None:  # the command: a Ctrl-C while the interpreter shuts down does not replace the exit code
        ignore_stop_signals()
    if line:
        print(line, file=sys.stderr)
    return code


if __name__ == "__main__":
    sys.exit(main())
