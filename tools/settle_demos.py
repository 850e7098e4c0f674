"""Where each planner demo comes to rest: its final state held for a while on plain MuJoCo (float64).

A search's best node may be a moment in motion (a box in flight, tipping over an edge). This tool takes
each demo's last state (``next/observation`` at its last step) and its last setpoint, holds that setpoint
on the task's MuJoCo model for ``--seconds``, and reports per demo: the object joints' values before and
after, what the object's geoms touch at the end, and Eq. 1 (d / d0 <= ε) before and after settling, against
the demo's own start (its tree's root) and goal.

    python tools/settle_demos.py runs/acceptance/planar_hand_throw --seconds 1 --out settled.json
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import shlex
import sys
from pathlib import Path

import mujoco
import numpy as np
import torch

from jacta_warp.files import write_json
from jacta_warp.planner.demos import load_demos
from jacta_warp.planner.rewards import goal_distance_ratio
from jacta_warp.task import Task, load_task


def object_contacts(m: mujoco.MjModel, d: mujoco.MjData, object_bodies: set[int]) -> list[str]:
    """Names of the geoms (or their bodies, for unnamed geoms) touching the object's bodies, sorted."""
    touching = set()
    for c in d.contact[: d.ncon]:
        for mine, other in ((c.geom1, c.geom2), (c.geom2, c.geom1)):
            if m.geom_bodyid[mine] in object_bodies and m.geom_bodyid[other] not in object_bodies:
                touching.add(m.geom(other).name or m.body(m.geom_bodyid[other]).name)
    return sorted(touching)


def goal_ratio(task: Task, qpos: np.ndarray, qvel: np.ndarray, start: np.ndarray, goal: np.ndarray) -> float:
    """d(s, s_g) / d(s_0, s_g) of Eq. 1 for one state, s_0 = ``start`` and s_g = ``goal`` [nq + nv]."""
    nq = task.nq
    s0, sg = torch.from_numpy(start).double(), torch.from_numpy(goal).double()
    ratio = goal_distance_ratio(
        task, torch.from_numpy(qpos), torch.from_numpy(qvel), s0[:nq], s0[nq:], sg[:nq], sg[nq:]
    )
    return float(ratio)


def settle(
    task: Task,
    qpos: np.ndarray,
    qvel: np.ndarray,
    setpoint: np.ndarray,
    seconds: float,
    reference: tuple[np.ndarray, np.ndarray] | None = None,
) -> dict:
    """Hold ``setpoint`` [nu] from (qpos [nq], qvel [nv]) for ``seconds``; the object before and after.
    ``reference``: (s_0, s_g) [nq + nv] of Eq. 1, default the task's nominal start and goal."""
    if reference is None:
        reference = tuple(
            torch.cat(pair).double().numpy()
            for pair in ((task.start_qpos, task.start_qvel), (task.goal_qpos, task.goal_qvel))
        )
    m = task.mj_model
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:] = qpos, qvel
    d.ctrl[task.actuators.numpy()] = setpoint
    object_q = task.object_qpos.numpy()
    object_bodies = {int(m.jnt_bodyid[m.joint(name).id]) for name in task.spec.object_joints}
    before = {"object_qpos": qpos[object_q].tolist(), "goal_ratio": goal_ratio(task, qpos, qvel, *reference)}
    mujoco.mj_step(m, d, nstep=round(seconds / m.opt.timestep))
    speed = float(np.abs(d.qvel[task.object_dofs.numpy()]).max())
    after = {
        "object_qpos": d.qpos[object_q].tolist(),
        "object_speed_max": speed,
        "touches": object_contacts(m, d, object_bodies),
        "goal_ratio": goal_ratio(task, d.qpos.copy(), d.qvel.copy(), *reference),
    }
    if not (np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all()):
        raise ValueError("the settling simulation went non-finite")
    return {"before": before, "after": after}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run", type=Path, help="a jacta-plan run folder (summary.json, demos/)")
    parser.add_argument("--seconds", type=float, default=1.0, help="how long to hold the last setpoint, s")
    parser.add_argument("--out", type=Path, help="JSON report (default: <run>/settled.json)")
    args = parser.parse_args(argv)
    summary_path, demos_path = args.run / "summary.json", args.run / "demos"
    if not summary_path.is_file() or not demos_path.is_dir():
        parser.error(f"{args.run} is not a jacta-plan run folder with demos (summary.json, demos/)")
    if args.seconds <= 0:
        parser.error("--seconds must be positive")
    summary = json.loads(summary_path.read_text())
    task = load_task(summary["task"])
    demos = load_demos(demos_path, task)  # planned with these task files, finite, well masked
    nq = task.nq
    results = []
    for i in range(demos.batch_size[0]):
        last = int(demos["mask"][i].sum()) - 1
        state = demos["next", "observation"][i, last].double().numpy()
        setpoint = demos["setpoint"][i, last].double().numpy()
        reference = demos["observation"][i, 0].double().numpy(), demos["goal"][i, 0].double().numpy()
        settled = settle(task, state[:nq], state[nq:], setpoint, args.seconds, reference)
        results.append({"demo": i, "steps": last + 1, **settled})
    eps = task.spec.success_threshold
    report = {
        "task": task.name,
        "run": str(args.run),
        "date": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
        "command": shlex.join(["python", "tools/settle_demos.py", *(sys.argv[1:] if argv is None else argv)]),
        "seconds": args.seconds,
        "success_threshold": eps,
        "success_after_settling": [r["after"]["goal_ratio"] <= eps for r in results],
        "demos": results,
    }
    write_json(args.out or args.run / "settled.json", report)
    for r in results:
        a = r["after"]
        print(
            f"demo {r['demo']}: object {np.round(a['object_qpos'], 3).tolist()} touches {a['touches']}, "
            f"d/d0 {r['before']['goal_ratio']:.3f} -> {a['goal_ratio']:.3f}"
        )
    return report


if __name__ == "__main__":
    main()
