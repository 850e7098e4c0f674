"""Peak contacts and constraints per world under random actions, and the capacity to set from them.

Each task is rolled out with ``BatchedSim.rollout`` for ``--seconds`` of simulated time with random
relative position actions (uniform in ±action magnitude, ``--k`` base steps each), on a simulator with
generous capacity (``--probe-nconmax``, ``--probe-njmax`` per world). After every physics step the
number of contacts of each world (``nacon`` split by ``contact.worldid``) and its constraint rows
(``nefc``) are read, so the peak within an action step counts too. The suggested capacity is the
peak times ``--margin``, rounded up to a multiple of 8 (contacts) or 16 (constraints).

Scenarios: ``random`` (relative commands uniform in ±action magnitude, the planner's random action)
and ``targets`` (each action commands a uniform random target in the ctrlrange: large, fast swings
into the object and the floor). ``--verify`` reruns ``random`` with the capacity of the task's
``task.yaml``. The script exits 1 if any world goes invalid or any buffer overflows. Results are
merged into the JSON report (tasks measured earlier stay), so tasks can be measured one at a time.

    python benchmarks/measure_capacity.py spot_box_grasp spot_ball_turn --nworld 32 --seconds 10 --verify
"""

from __future__ import annotations

import argparse
import contextlib
import datetime as dt
import importlib.metadata
import json
import math
import os
import platform
import shlex
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import mujoco
import mujoco_warp as mjw
import torch
import warp as wp

from jacta_warp.files import write_json
from jacta_warp.sim import BatchedSim
from jacta_warp.task import Task, load_task

wp.config.quiet = True

RESULTS = Path(__file__).resolve().parent.parent / "benchmarks" / "results"
CAPACITY_OVERFLOW = int(mjw.OverflowType.ALL) & ~int(mjw.OverflowType.ITERATIONS | mjw.OverflowType.LS_ITERATIONS)
"""Overflow bits that mean lost contacts or constraints (as BatchedSim counts them)."""


class StepProbe:
    """Counts contacts and constraint rows of every world after each ``mujoco_warp.step`` on one Data."""

    def __init__(self, sim: BatchedSim):
        self.sim = sim
        self.peak_contacts = torch.zeros(sim.nworld, dtype=torch.long)
        """[nworld] most contacts seen in each world."""
        self.peak_nefc = torch.zeros(sim.nworld, dtype=torch.long)
        """[nworld] most constraint rows seen in each world."""
        self.peak_total_contacts = 0
        """Most contacts seen in all worlds together (the shared pool)."""
        self.overflow_steps = 0
        self.steps = 0

    def record(self) -> None:
        d = self.sim.data
        nacon = int(wp.to_torch(d.nacon)[0])
        world = wp.to_torch(d.contact.worldid)[:nacon].long().cpu()
        counts = torch.bincount(world.clamp(0, self.sim.nworld - 1), minlength=self.sim.nworld)
        self.peak_contacts = torch.maximum(self.peak_contacts, counts)
        self.peak_nefc = torch.maximum(self.peak_nefc, wp.to_torch(d.nefc).long().cpu())
        self.peak_total_contacts = max(self.peak_total_contacts, nacon)
        self.overflow_steps += int(((wp.to_torch(d.overflow) & CAPACITY_OVERFLOW) != 0).any())
        self.steps += 1


@contextlib.contextmanager
def probing(probe: StepProbe) -> Iterator[None]:
    """Run ``probe.record`` after every ``mujoco_warp.step`` on the probe's Data (eager launches only)."""
    step = mjw.step

    def recorded_step(m: mjw.Model, d: mjw.Data) -> None:
        step(m, d)
        if d is probe.sim.data:
            probe.record()

    mjw.step = recorded_step
    try:
        yield
    finally:
        mjw.step = step


def random_rollouts(sim: BatchedSim, scenario: str, seconds: float, k: int, generator: torch.Generator) -> dict:
    """Roll out random actions for ``seconds`` of simulated time; returns invalid-world counts.

    ``random``: relative commands uniform in ±action magnitude. ``targets``: each action commands a
    uniform random absolute target in the actuators' ctrlrange (large, fast swings that hit things).
    """
    task = sim.task
    state = sim.default_state()
    n_actions = math.ceil(seconds / (k * task.action_time_step))
    magnitude = task.action_magnitude.to(sim.device)
    lower, upper = task.ctrl_lower.to(sim.device), task.ctrl_upper.to(sim.device)
    robot_qpos = task.robot_qpos.to(sim.device)
    invalid = 0
    invalid_worlds = torch.zeros(sim.nworld, dtype=torch.bool)
    for _ in range(n_actions):
        noise = torch.rand(sim.nworld, task.nu, generator=generator).to(sim.device)
        if scenario == "random":
            action = (noise * 2 - 1) * magnitude
        else:
            action = lower + noise * (upper - lower) - state["qpos"][:, robot_qpos]
        out = sim.rollout(state, action, k)
        bad = ~out["valid"].cpu()
        invalid += int(bad.sum())
        invalid_worlds |= bad
        state = out.exclude("sensor", "valid")
    return {
        "actions_per_world": n_actions,
        "simulated_s": round(n_actions * k * task.action_time_step, 3),
        "invalid_rollouts": invalid,
        "worlds_ever_invalid": int(invalid_worlds.sum()),
    }


def round_up(value: float, multiple: int) -> int:
    return int(math.ceil(value / multiple) * multiple)


def run_scenario(task: Task, scenario: str, capacity: str, args: argparse.Namespace) -> dict:
    """One probed run of ``scenario`` with the ``probe`` capacity or the ``task`` (``task.yaml``) capacity."""
    if capacity == "task" and task.spec.capacity is None:
        return {"skipped": "task.yaml sets no capacity"}
    sizes = {"nconmax": args.probe_nconmax, "njmax": args.probe_njmax} if capacity == "probe" else {}
    generator = torch.Generator().manual_seed(args.seed)
    sim = BatchedSim(task, args.nworld, args.device, use_graph=False, **sizes)
    probe = StepProbe(sim)
    start = time.perf_counter()
    with probing(probe):
        run = random_rollouts(sim, scenario, args.seconds, args.k, generator)
    return {
        "capacity": {"source": capacity, "nconmax": sim.nconmax, "njmax": sim.njmax},
        "physics_steps": probe.steps,
        "wall_s": round(time.perf_counter() - start, 1),
        **run,
        "overflow_steps": probe.overflow_steps,
        "peak_contacts_per_world": int(probe.peak_contacts.max()),
        "mean_peak_contacts_per_world": round(float(probe.peak_contacts.float().mean()), 2),
        "peak_contacts_all_worlds": probe.peak_total_contacts,
        "peak_nefc_per_world": int(probe.peak_nefc.max()),
        "mean_peak_nefc_per_world": round(float(probe.peak_nefc.float().mean()), 2),
    }


def measure(task: Task, args: argparse.Namespace) -> dict:
    """Every scenario of ``--scenarios`` with probe capacity, the capacity they suggest, and (``--verify``)
    the ``random`` scenario again with the capacity of the task's ``task.yaml``."""
    runs = {s: run_scenario(task, s, "probe", args) for s in args.scenarios}
    peak_con = max(r["peak_contacts_per_world"] for r in runs.values())
    peak_efc = max(r["peak_nefc_per_world"] for r in runs.values())
    result = {
        "nq": task.nq,
        "nv": task.nv,
        "nu": task.nu,
        "ngeom": task.mj_model.ngeom,
        "scenarios": runs,
        "peak_contacts_per_world": peak_con,
        "peak_nefc_per_world": peak_efc,
        "suggested_capacity": {
            "nconmax": max(8, round_up(peak_con * args.margin, 8)),
            "njmax": max(16, round_up(peak_efc * args.margin, 16)),
        },
        "task_capacity": None if task.spec.capacity is None else vars(task.spec.capacity),
    }
    if args.verify:
        result["verify_random_with_task_capacity"] = run_scenario(task, "random", "task", args)
    return result


def _print_run(label: str, run: dict) -> None:
    if "skipped" in run:
        print(f"  {label}: skipped ({run['skipped']})")
        return
    print(
        f"  {label}: peak contacts/world {run['peak_contacts_per_world']}, peak nefc/world "
        f"{run['peak_nefc_per_world']}, invalid rollouts {run['invalid_rollouts']}, overflow steps "
        f"{run['overflow_steps']} with {run['capacity']}, {run['wall_s']} s",
        flush=True,
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("tasks", nargs="+", help="task names (envs/<name>)")
    parser.add_argument("--nworld", type=int, default=32, help="worlds per task")
    parser.add_argument("--seconds", type=float, default=10.0, help="simulated time per world and scenario, s")
    parser.add_argument("--k", type=int, default=1, help="base action steps per random action (1..3)")
    parser.add_argument(
        "--scenarios", type=lambda v: v.split(","), default=["random", "targets"], help="random,targets"
    )
    parser.add_argument("--verify", action="store_true", help="rerun 'random' with the task.yaml capacity")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--margin", type=float, default=2.0, help="suggested capacity = peak x margin")
    parser.add_argument("--probe-nconmax", type=int, default=256, help="contacts per world while probing")
    parser.add_argument("--probe-njmax", type=int, default=1024, help="constraint rows per world while probing")
    parser.add_argument(
        "--out", type=Path, default=None, help="JSON report; tasks already in it are kept (default benchmarks/results/)"
    )
    args = parser.parse_args(argv)
    unknown = set(args.scenarios) - {"random", "targets"}
    if unknown:
        parser.error(f"unknown scenarios {sorted(unknown)} (random, targets)")

    date = dt.datetime.now(dt.UTC)
    command = shlex.join(["benchmarks/measure_capacity.py", *(argv if argv is not None else sys.argv[1:])])
    out = args.out or RESULTS / f"capacity_{args.device}_{date:%Y%m%d}.json"
    report = json.loads(out.read_text()) if out.is_file() else {}
    report.update(
        device=args.device,
        device_name=f"{platform.machine()} ({os.cpu_count()} cores)",
        versions={
            "python": platform.python_version(),
            "torch": torch.__version__,
            "warp": wp.__version__,
            "mujoco": mujoco.__version__,
            "mujoco_warp": importlib.metadata.version("mujoco-warp"),
        },
    )
    tasks = report.setdefault("tasks", {})
    failed = []
    for name in args.tasks:
        task = load_task(name)
        print(f"{name}: {args.nworld} worlds, {args.seconds:g} s of simulated time per run", flush=True)
        r = measure(task, args)
        for scenario, run in r["scenarios"].items():
            _print_run(f"{scenario} (probe capacity)", run)
        verify = r.get("verify_random_with_task_capacity")
        if verify is not None:
            _print_run("random (task.yaml capacity)", verify)
        runs = [*r["scenarios"].values(), *([verify] if verify else [])]
        if any(run.get("invalid_rollouts") or run.get("overflow_steps") for run in runs):
            failed.append(name)
        print(f"  suggested {r['suggested_capacity']}, task.yaml {r['task_capacity']}", flush=True)
        settings = {k: (str(v) if isinstance(v, Path) else v) for k, v in vars(args).items() if k != "tasks"}
        tasks[name] = {"date": date.isoformat(timespec="seconds"), "command": command, "settings": settings, **r}
    earlier = [n for n in report.get("failed", []) if n not in args.tasks]  # failures of tasks not rerun now
    report["failed"] = sorted({*earlier, *failed})
    out.parent.mkdir(parents=True, exist_ok=True)
    write_json(out, report)
    print(f"wrote {out}" + (f"; FAILED: {failed}" if failed else ""))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
