"""Stream a trained jacta-train policy to Spot (bosdyn-client 5.x), or dry-run it on a MuJoCo twin.

    python tools/deploy_spot.py --checkpoint RUN_DIR                       # dry run on the twin
    python tools/deploy_spot.py --checkpoint RUN_DIR --hostname HOST --execute
    python tools/deploy_spot.py --checkpoint RUN_DIR --hostname spot1=H1 --hostname spot2=H2 --execute

One loop serves both: every ``1 / rate_hz`` s it reads the joint states, at every action boundary
(``action_time_step``, 0.4 s) evaluates π(s, s_g) on the measured state and starts the simulator's
first-order hold from the last setpoint to ``clamp(q_measured + a α_max, ctrl range)``, and sends
the hold's reference at this tick: ``setpoint + min(c / n, 1) (target - setpoint)`` for the c-th
tick (c = 1..n) of the n = rate_hz · action_time_step ticks of the action, exactly the sampling
of ``jacta_warp.sim``'s ``_foh_reference``. Velocity commands are zero, the gains are the MJCF
position actuators' (kp, kv) and the feed-forward load is the model's gravity compensation
(``gravcomp`` bodies) at the setpoint, so the robot's servo law k_q_p (q* - q) + k_qd_p (0 - q̇) +
load is the twin's actuator law.

Robot path (``--execute``): authenticate (BOSDYN_CLIENT_USERNAME / BOSDYN_CLIENT_PASSWORD, else a
prompt), time sync, refuse when E-stopped or no E-stop endpoint is registered, take the body lease
(kept alive, returned at exit), power on, stand or sit, start the robot state stream, activate
joint control and stream ``JointControlStreamRequest``s (positions, zero velocity, load, gains,
``velocity_safety_limit`` and an ``end_time`` ``command_horizon_s`` ahead, so a stalled stream
stops the robot). ``--mode arm-trajectory`` drives arm-only tasks with one ``ArmJointMoveCommand``
per action instead (no joint-control licence needed).

Safety: commands clamped to the model's joint ranges (less a margin), policy targets to the ctrl
ranges as in simulation; each message's position change limited to ``max_joint_speed / rate_hz``;
gains ramped in over ``gain_ramp_s`` while the feed-forward load blends from the load measured at
activation to the model's; the joints then move to the task's start pose at ``move_speed``. A
watchdog, checked every tick, stops the stream and brings the robot to a safe state (sit, safe
power off, lease returned) on stale or non-finite joint or object state, a non-finite action, a
loop more than ``command_horizon_s`` behind (the robot has stopped itself by then), an E-stop, a
closed stream or Ctrl-C. The tool refuses to start when the checkpoint's metadata disagrees with
the task files or its joints are not the robot's.

Joints are matched by name: the checkpoint's ``robot_joints`` are Spot's SDK joint names
(``fl.hx`` .. ``hr.kn``, ``arm0.sh0`` .. ``arm0.f1x``), prefixed ``<robot>/`` in multi-robot tasks;
each ``--hostname PREFIX=HOST[:PORT]`` serves the joints of that prefix. Joints of the robot that the
policy does not drive are held at their activation pose with the SDK example's gains and their
activation load as feed-forward.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Literal

import mujoco
import numpy as np
import torch
from spot_deploy.deployment import (
    SPOT_JOINTS,
    DeployError,
    Deployment,
    Safety,
    parse_hostname,
    prepare,
)
from spot_deploy.objects import UdpObjects
from spot_deploy.schedule import Schedule
from spot_deploy.spot_link import Connection, SpotLink, credentials
from spot_deploy.twin import Link, ObjectState, Twin, TwinLink

from jacta_rl.policy import load_policy
from jacta_warp.files import write_json
from jacta_warp.planner.rewards import goal_distance_ratio


def _p99(x: np.ndarray) -> float:
    return float(np.quantile(x, 0.99))


class Stop(Exception):
    """The watchdog stops the run; the message says why."""


def observation(dep: Deployment, q: np.ndarray, qd: np.ndarray, objects: ObjectState) -> torch.Tensor:
    """Policy input s = (qpos, qvel) [nq + nv] from policy joints q, q̇ [nu] and the object joints' state."""
    task, m = dep.task, dep.task.mj_model
    qpos, qvel = np.zeros(task.nq), np.zeros(task.nv)
    qpos[task.robot_qpos.numpy()], qvel[task.robot_dofs.numpy()] = q, qd
    for name in task.spec.object_joints:
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
        qpos[task.layout.qpos_of(j)], qvel[task.layout.dofs_of(j)] = objects.qpos[name], objects.qvel[name]
    return torch.from_numpy(np.concatenate((qpos, qvel))).float()


def goal_ratio(dep: Deployment, obs: torch.Tensor, start: torch.Tensor) -> float:
    """d(s, s_g) / d(s_0, s_g) of Eq. 1 (success when <= the task's threshold)."""
    nq = dep.task.nq
    return float(goal_distance_ratio(dep.task, obs[:nq], obs[nq:], start[:nq], start[nq:]))


def run(
    dep: Deployment,
    schedule: Schedule,
    links: list[Link],
    objects: Twin | UdpObjects,
    safety: Safety,
    twin: Twin | None,
    twin_is_robot: bool,
) -> dict:
    """The control loop at ``schedule.rate`` Hz until the schedule ends or the watchdog stops it.

    ``twin`` is stepped every tick: with every setpoint when it is the robot (dry run), else (the
    object source ``sim`` beside a real robot) holding the task's start pose until the policy's
    first action, since the robot's ramp and move start from its own pose. Returns the run's
    summary (no link is closed here).
    """
    goal = torch.cat((dep.task.goal_qpos, dep.task.goal_qvel))
    period = 1.0 / schedule.rate
    lateness, policy_s, summary = [], [], {"stop_reason": None}
    obs = start_obs = None
    tick = 0

    def measured() -> tuple[np.ndarray, np.ndarray]:
        q, qd = np.zeros(dep.nu), np.zeros(dep.nu)
        now = time.perf_counter()
        for i, link in enumerate(links):
            reason = link.failure()
            if reason is not None:
                raise Stop(reason)
            state, joints = link.state(), dep.joints_of(i)
            age = now - state.received
            if age > safety.state_timeout_s:
                raise Stop(f"joint state of robot {i} is {age * 1e3:.0f} ms old")
            q[joints] = state.position[dep.sdk_index[joints]]
            qd[joints] = state.velocity[dep.sdk_index[joints]]
        if not (np.isfinite(q).all() and np.isfinite(qd).all()):
            raise Stop("non-finite joint state")
        return q, qd

    def object_state() -> ObjectState:
        try:
            state = objects.objects()
        except DeployError as err:
            raise Stop(str(err)) from err
        age = time.perf_counter() - state.received
        if age > safety.object_timeout_s:
            raise Stop(f"object pose is {age * 1e3:.0f} ms old" if math.isfinite(age) else "no object pose yet")
        values = [*state.qpos.values(), *state.qvel.values()]
        if not all(np.isfinite(v).all() for v in values):
            raise Stop("non-finite object pose")
        return state

    try:
        q, qd = measured()
        schedule.begin(q)
        t0 = time.perf_counter()
        for tick in range(schedule.total):
            deadline = t0 + tick * period
            pause = deadline - time.perf_counter()
            if pause > 0:
                time.sleep(pause)
            lateness.append(time.perf_counter() - deadline)
            q, qd = measured()
            if schedule.is_action_start(tick):
                started = time.perf_counter()
                obs = observation(dep, q, qd, object_state())
                start_obs = obs if start_obs is None else start_obs
                action = dep.policy(obs, goal).numpy().astype(np.float64)
                if not np.isfinite(action).all():
                    raise Stop("non-finite policy output")
                schedule.start_action(q, action)
                policy_s.append(time.perf_counter() - started)
            setpoint = schedule.setpoint(tick)
            behind = time.perf_counter() - deadline
            if behind > safety.command_horizon_s:  # the robot has stopped itself: do not resume
                raise Stop(f"control loop stalled for {behind * 1e3:.0f} ms")
            for i, link in enumerate(links):
                link.send(setpoint, dep.joints_of(i), tick)
            if twin is not None:
                following = twin_is_robot or setpoint.phase in ("policy", "hold")
                twin.step(setpoint.positions if following else schedule.start)
        q, qd = measured()
        obs = observation(dep, q, qd, object_state())
    except Stop as stop:
        summary["stop_reason"] = str(stop)
    except KeyboardInterrupt:
        summary["stop_reason"] = "interrupted (Ctrl-C)"
    summary["stopped_at"] = time.time()
    late = np.array(lateness) if lateness else np.zeros(1)
    ratio = goal_ratio(dep, obs, start_obs) if obs is not None and start_obs is not None else None
    summary.update(
        completed=summary["stop_reason"] is None,
        ticks=len(lateness),
        planned_ticks=schedule.total,
        actions=len(policy_s),
        rate_hz=schedule.rate,
        goal_distance_ratio=ratio,
        success=ratio is not None and ratio <= dep.task.spec.success_threshold,
        tick_lateness_ms={k: 1e3 * float(f(late)) for k, f in (("mean", np.mean), ("p99", _p99), ("max", np.max))},
        overruns=int((late > period).sum()),
        policy_ms={"mean": 1e3 * float(np.mean(policy_s or [0.0])), "max": 1e3 * float(np.max(policy_s or [0.0]))},
        clamped_messages=schedule.clamped,
    )
    return summary


# ----------------------------------------------------------------------------- command line
def auto_posture(dep: Deployment) -> Literal["stand", "sit"]:
    """``sit`` when the task starts with every driven knee folded beyond -2.2 rad (Spot sits near
    -2.6 rad and stands near -1.5 rad), else ``stand``; arm-only tasks stand."""
    knees = [i for i, j in enumerate(dep.sdk_index) if SPOT_JOINTS[j].endswith(".kn")]
    start = dep.task.start_qpos.numpy()[dep.task.robot_qpos.numpy()]
    return "sit" if knees and (start[knees] < -2.2).all() else "stand"


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--checkpoint", required=True, type=Path, help="jacta-train run folder (or its checkpoint.pt)")
    p.add_argument(
        "--hostname",
        action="append",
        type=parse_hostname,
        default=[],
        help="robot address [PREFIX=]HOST[:PORT]; one per robot prefix of a multi-robot task (needed with --execute)",
    )
    p.add_argument("--rate-hz", type=float, default=100.0, help="command stream rate, Hz")
    p.add_argument(
        "--object-source", default="sim", help="udp://HOST:PORT (motion-capture JSON packets) or sim (the twin)"
    )
    p.add_argument("--execute", action="store_true", help="drive the robot (default: dry run on the twin)")
    p.add_argument("--mode", choices=("joint-stream", "arm-trajectory"), default="joint-stream")
    p.add_argument("--posture", choices=("auto", "stand", "sit"), default="auto")
    p.add_argument("--actions", type=int, default=None, help="policy actions to run (default: the task horizon)")
    p.add_argument("--port", type=int, default=443, help="robot gRPC port")
    p.add_argument("--robot-cert", type=Path, default=None, help="CA certificate of the robot (default: bosdyn's)")
    p.add_argument("--out", type=Path, default=None, help="report folder (default RUN_DIR/deploy/<mode>_<time>)")
    for f in dataclasses.fields(Safety):
        p.add_argument(f"--{f.name.replace('_', '-')}", type=float, default=f.default, dest=f.name)
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> dict:
    """Run the CLI; returns the summary it writes to ``<out>/summary.json``."""
    args = parse_args(argv)
    torch.set_num_threads(1)  # a 4 x 256 MLP: one thread is fastest, and the loop keeps its jitter low
    safety = Safety(**{f.name: getattr(args, f.name) for f in dataclasses.fields(Safety)})
    if args.execute and not args.hostname:
        raise DeployError("--execute needs --hostname")
    policy = load_policy(args.checkpoint)
    robots = [r.prefix for r in args.hostname] if args.execute else None
    dep = prepare(policy, robots, safety)
    schedule = Schedule(dep, args.rate_hz, safety, args.actions or dep.task.horizon)
    twin = Twin(dep, args.rate_hz) if args.object_source == "sim" or not args.execute else None
    label = "execute" if args.execute else "dry_run"
    run_dir = args.checkpoint if args.checkpoint.is_dir() else args.checkpoint.parent
    out = args.out or run_dir / "deploy" / f"{label}_{time.strftime('%Y%m%d_%H%M%S')}"
    out.mkdir(parents=True, exist_ok=True)
    objects = twin if args.object_source == "sim" else UdpObjects(dep, args.object_source)
    links: list = []
    stop_signals = (signal.SIGINT, signal.SIGTERM)
    previous = {sig: signal.getsignal(sig) for sig in stop_signals}
    if threading.current_thread() is threading.main_thread():
        for sig in stop_signals:  # Ctrl-C and SIGTERM stop the loop even where the parent ignored SIGINT
            signal.signal(sig, signal.default_int_handler)
    try:
        if args.execute:
            user, password = credentials()
            connection = Connection(port=args.port, cert=args.robot_cert, username=user, password=password)
            posture = auto_posture(dep) if args.posture == "auto" else args.posture
            for i, robot in enumerate(args.hostname):
                links.append(SpotLink(robot, dep, i, schedule, safety, connection, args.mode, posture))
                links[-1].connect()
            for link in links:
                link.take_over()
            summary = run(dep, schedule, links, objects, safety, twin, twin_is_robot=False)
        else:
            links += [TwinLink(twin, dep, safety, i) for i in range(len(dep.robots))]
            summary = run(dep, schedule, links, objects, safety, twin, twin_is_robot=True)
            names = policy.metadata["robot_joints"]
            stream = {
                prefix or "spot": {"joints": [names[j] for j in link.joints], "messages": link.record}
                for prefix, link in zip(dep.robots, links, strict=True)
            }
            write_json(out / "stream.json", stream)
    finally:
        for link in links:
            if isinstance(link, SpotLink):
                link.close()
        if isinstance(objects, UdpObjects):
            objects.close()
        if threading.current_thread() is threading.main_thread():
            for sig, handler in previous.items():
                signal.signal(sig, handler)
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
        events={link.spec.prefix or "spot": link.events for link in links if isinstance(link, SpotLink)},
        stream_closed_at=[link.stream_closed_at for link in links if isinstance(link, SpotLink)],
    )
    write_json(out / "summary.json", summary)
    status = "completed" if summary["completed"] else f"stopped: {summary['stop_reason']}"
    print(
        f"{label} {status}; {summary['ticks']} ticks at {args.rate_hz:g} Hz, {summary['actions']} actions, "
        f"success={summary['success']} (d/d0 = {summary['goal_distance_ratio']}), "
        f"lateness p99 {summary['tick_lateness_ms']['p99']:.2f} ms; report in {out}",
        flush=True,
    )
    return summary


if __name__ == "__main__":
    try:
        sys.exit(0 if main()["completed"] else 1)
    except DeployError as err:
        sys.exit(f"deploy_spot: {err}")
