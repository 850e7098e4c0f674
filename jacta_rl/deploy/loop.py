"""The control loop shared by the dry run and the robot: read the joints, evaluate the policy at each action
boundary, build every robot's command (checked by its guard), send them, step the twin; stop on the
watchdog's first complaint."""

from __future__ import annotations

import math
import time

import mujoco
import numpy as np
import torch

from jacta_rl.deploy.deployment import Deployment
from jacta_rl.deploy.errors import DeployError, Stop, UnsafeCommand
from jacta_rl.deploy.objects import UdpObjects
from jacta_rl.deploy.schedule import Schedule
from jacta_rl.deploy.settings import Safety
from jacta_rl.deploy.twin import Link, ObjectState, Twin
from jacta_warp.planner.rewards import goal_distance_ratio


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


def _stats_ms(x: list[float]) -> dict[str, float]:
    a = np.array(x) if x else np.zeros(1)
    return {"mean": 1e3 * float(a.mean()), "p99": 1e3 * float(np.quantile(a, 0.99)), "max": 1e3 * float(a.max())}


def _summary(
    schedule: Schedule,
    stop_reason: str | None,
    stopped_at: float,
    *,
    measured: str,
    sent: int = 0,
    planned: int | None = None,
    actions: int = 0,
    ratio: float | None = None,
    success: bool = False,
    lateness: list[float] | None = None,
    policy_s: list[float] | None = None,
) -> dict:
    """The run summary's keys (see ``run``); ``stopped_at`` is ``time.time()`` when the loop stopped."""
    lateness, policy_s = lateness or [], policy_s or []
    return {
        "stop_reason": stop_reason,
        "stopped_at": stopped_at,
        "completed": stop_reason is None,
        "ticks_sent": sent,
        "planned_ticks": planned,
        "actions": actions,
        "rate_hz": schedule.rate,
        "goal_distance_ratio": ratio,
        "goal_distance_ratio_measured": measured,
        "success": success,
        "tick_lateness_ms": _stats_ms(lateness),
        "overruns": int((np.array(lateness) > 1.0 / schedule.rate).sum()),
        "policy_ms": {k: v for k, v in _stats_ms(policy_s).items() if k != "p99"},
        "clamped_messages": schedule.clamped,
    }


def not_started(schedule: Schedule, reason: str) -> dict:
    """The summary of a run that stopped before its control loop (e.g. a robot failed to power on after its
    lease was taken): nothing was sent, nothing is claimed; the keys are those of ``run``'s summary."""
    return _summary(schedule, reason, time.time(), measured="never (the control loop did not start)")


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
    first action, since the robot's ramp and move start from its own pose. Each tick every robot's
    command is built and checked before any is sent, so an unsafe command reaches no robot. Returns
    the run's summary (no link is closed here): ``ticks_sent`` counts ticks whose commands went to
    every robot, ``actions`` the policy actions whose first command was sent, and ``success`` is only
    claimed for a completed run, from the state measured after its last tick.
    """
    goal = torch.cat((dep.task.goal_qpos, dep.task.goal_qvel))
    period = 1.0 / schedule.rate
    lateness, policy_s = [], []
    stop_reason, obs, start_obs, final = None, None, None, False
    tick = sent = actions = 0
    planned = None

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
        planned = schedule.total
        t0 = time.perf_counter()
        for tick in range(schedule.total):
            deadline = t0 + tick * period
            pause = deadline - time.perf_counter()
            if pause > 0:
                time.sleep(pause)
            lateness.append(time.perf_counter() - deadline)
            q, qd = measured()
            action_start = schedule.is_action_start(tick)
            if action_start:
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
            commands = [link.command(setpoint, tick) for link in links]
            for link, command in zip(links, commands, strict=True):
                link.send(command, tick)
            sent, actions = sent + 1, actions + action_start
            if twin is not None:
                following = twin_is_robot or setpoint.phase in ("policy", "hold")
                twin.step(setpoint.positions if following else schedule.start)
        q, qd = measured()
        obs, final = observation(dep, q, qd, object_state()), True
    except UnsafeCommand as err:
        stop_reason = f"unsafe command withheld at tick {tick}: {err}"
    except Stop as stop:
        stop_reason = str(stop)
    except KeyboardInterrupt:
        stop_reason = "interrupted (Ctrl-C)"
    stopped_at = time.time()
    ratio = goal_ratio(dep, obs, start_obs) if obs is not None and start_obs is not None else None
    return _summary(
        schedule,
        stop_reason,
        stopped_at,
        measured="after the last tick" if final else "at the last action start",
        sent=sent,
        planned=planned,
        actions=int(actions),
        ratio=ratio,
        success=final and ratio is not None and ratio <= dep.task.spec.success_threshold,
        lateness=lateness,
        policy_s=policy_s,
    )
