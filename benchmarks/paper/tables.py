"""The paper's tables: Table 6 (wall-clock times and dimensions) and Table 5 (solution lengths in steps).

Both are read from units the figures run too, so after ``fig2`` and ``fig3`` with the same options
(tasks, seeds, device, budgets, --planner/--plan/--train) they run nothing new:

- single solution: the search seconds a Fig. 2 unit (one tree, the planner as jacta-plan runs it) took
  until its progress first reached the task's solution line 1 - ε of Eq. 1;
- multiple solutions: the search seconds of a demo-planning unit (jacta-plan, 16 trees, each tree's
  best path a demo), the demos the policies learn from;
- policy training: the wall time of a demos-25 % jacta-train unit (it stops at eval success 1.0);
- observation dimension: state and goal (2 (nq + nv)); action dimension: nu;
- planner solution length: base action steps (0.4 s) of a demo until it first meets Eq. 1, over the
  demos of a demo-planning unit that do;
- policy solution length: steps of a noiseless episode of the trained demos-25 % policy (the
  checkpoint at the end of training) until it first meets Eq. 1, over the episodes that do.
Each figure is the mean over seeds of the per-seed means, beside the paper's value.

A third table, not numbered in the paper, is its App. C.3.4 statement on the pre-trained policy alone
(``table_imitation``, its own ``il_only`` units: demo planning as for ``fig3``, then π_IL pre-trained and
evaluated with no RL epoch).
"""

from __future__ import annotations

from pathlib import Path

import torch

from benchmarks.paper.learning import (
    TRAIN_SETTINGS,
    TrainSetting,
    plan_folder,
    run_record,
    run_units,
    train_folder,
)
from benchmarks.paper.options import Options
from benchmarks.paper.planning import EXPERIMENTS, Setting, mean_std, node_budget, search_unit, unit_overrides
from benchmarks.paper.store import finished, provenance, say
from jacta_warp.files import read_json, write_json, write_text
from jacta_warp.planner.demos import load_demos
from jacta_warp.task import Task, load_task

PAPER_TIMING = {
    "box_push": (3.1, 15.3, 19.6, 8, 1),
    "box_push_2d": (7.6, 13.9, 19.5, 16, 2),
    "planar_hand": (6.7, 15.9, 5.9, 28, 4),
    "floating_hand": (8.6, 17.5, 16.4, 36, 6),
    "allegro_hand": (3.8, 43.7, 67.0, 98, 18),
    "spot_box_grasp": (7.7, 40.0, 68.9, 54, 7),
    "spot_ball_turn": (4.1, 57.6, 58.1, 74, 12),
    "spot_stool_lift": (8.5, 56.2, 46.4, 84, 14),
}
"""The paper's Table 6: single solution (s), multiple solutions (s), policy training (min), observation
and action dimension, by our task names (box grasp, ball turn, stool lift are the spot_* tasks)."""
PAPER_LENGTHS = {
    "box_push": (80.4, 59.4),
    "box_push_2d": (110.6, 37.6),
    "planar_hand": (72.6, 17.0),
    "floating_hand": (81.2, 47.8),
    "allegro_hand": (41.0, 30.4),
    "spot_box_grasp": (43.4, 21.2),
    "spot_ball_turn": (34.0, 21.2),
    "spot_stool_lift": (57.8, 28.4),
}
"""The paper's Table 5: solution lengths in steps, planner and trained policy."""


def mean(values: list[float | None]) -> float | None:
    present = [v for v in values if v is not None]
    return sum(present) / len(present) if present else None


def _fmt(value: float | None, digits: int = 1) -> str:
    return "–" if value is None else f"{value:.{digits}f}"


def _run_setting_units(options: Options, name: str) -> tuple[dict, list[Task], TrainSetting]:
    """What a table starts with: the provenance (taken first), the tasks, and every unit of the training
    setting ``name`` (with its demo plans) run or reused."""
    started = provenance(options.argv, options.torch_device)
    tasks = [load_task(task) for task in options.tasks]
    setting = TRAIN_SETTINGS[name]
    run_units(tasks, [setting], options)
    return started, tasks, setting


def single_solution_seconds(task: Task, options: Options, position: str) -> list[float | None]:
    """Per seed: search seconds of the Fig. 2 unit until progress first reached 1 - ε (None: never)."""
    fig2 = EXPERIMENTS["fig2"]
    budget = node_budget(task.name, options.nodes, fig2.nodes)
    out = []
    for seed in options.seeds:
        keys = unit_overrides(
            fig2, Setting("planner"), seed, budget, options.device, options.batch_per_tree, options.planner
        )
        record = search_unit(task, keys, "planner", options.runs, not options.quiet, position)
        out.append(record["time_to_solution"]["seconds"] if record["time_to_solution"] else None)
    return out


def run_timing(options: Options) -> dict:
    started, tasks, demos25 = _run_setting_units(options, "demos25")
    rows = []
    for i, task in enumerate(tasks):
        single = single_solution_seconds(task, options, f"[fig2 units, task {i + 1}/{len(tasks)}]")
        plans = [read_json(plan_folder(task, s, options) / "summary.json") for s in options.seeds]
        training = [run_record(task, demos25, s, options) for s in options.seeds]
        rows.append(
            {
                "task": task.name,
                "single_solution_s": single,
                "multiple_solutions_s": [p["search_seconds"] for p in plans],
                "demo_trees": [len(p["nodes"]) for p in plans],
                "policy_training_min": [r["training_seconds"] / 60 for r in training],
                "policy_solved": [any(s >= 1.0 for s in r["success_rate"]) for r in training],
                "observation_dim": 2 * (task.nq + task.nv),
                "action_dim": task.nu,
                "paper": dict(
                    zip(
                        ("single_s", "multiple_s", "training_min", "obs_dim", "action_dim"),
                        PAPER_TIMING[task.name],
                        strict=True,
                    )
                )
                if task.name in PAPER_TIMING
                else None,
            }
        )
    result = {
        "experiment": "table_timing",
        "title": "Wall-clock times and dimensions of planning and policy learning",
        "paper": "Appendix C.3.2 Timing comparison (Table 6, tab:timings)",
        "notes": __doc__,
        **started,
        **finished(),
        "tasks": list(options.tasks),
        "seeds": list(options.seeds),
        "rows": rows,
    }
    header = "| Task | Single sol. (s) | Multiple sol. (s) | Policy training (min) | Obs. dim. | Action dim. |"
    lines = [header, "|---|---|---|---|---|---|"]
    for row in rows:
        paper = row["paper"]
        ours = (mean(row["single_solution_s"]), mean(row["multiple_solutions_s"]), mean(row["policy_training_min"]))
        theirs = (paper["single_s"], paper["multiple_s"], paper["training_min"]) if paper else (None, None, None)
        cells = [_fmt(v) + ("" if p is None else f" ({p})") for v, p in zip(ours, theirs, strict=True)]
        found = sum(v is not None for v in row["single_solution_s"])
        cells[0] += f" [{found}/{len(row['single_solution_s'])} found]"
        solved = sum(row["policy_solved"])
        cells[2] += f" [{solved}/{len(row['policy_solved'])} reached success 1.0]"  # the others stopped at --epochs
        dims = f"{row['observation_dim']} ({paper['obs_dim']})" if paper else str(row["observation_dim"])
        acts = f"{row['action_dim']} ({paper['action_dim']})" if paper else str(row["action_dim"])
        lines.append(f"| {row['task']} | {' | '.join(cells)} | {dims} | {acts} |")
    caption = (
        f"Ours on {result['device_name']} (mean over seeds {list(options.seeds)}), the paper's in brackets. "
        f"Made by `{result['command']}` on {result['date']}, commit {result['git_commit']}; "
        f"load average {result['load_average_at_start']:.1f} at the start, "
        f"{result['load_average_at_end']:.1f} at the end (units made by earlier commands, e.g. `fig3`, were timed "
        "under the load of their own run). A training run that did not reach success 1.0 stopped at its epoch "
        "cap: its time is the cap's, not the time to a policy."
    )
    _write(options, "table_timing", result, "\n".join([*lines, "", caption, ""]))
    return result


def planner_solution_steps(plan: Path) -> tuple[list[int], int]:
    """Base steps until each demo of a demo-planning unit first meets Eq. 1 (demos that do), and the demo count."""
    demos = load_demos(plan / "demos")
    success = demos["next", "success"][..., 0] & demos["mask"]
    reached = success.any(dim=1)
    first = success.int().argmax(dim=1) + 1
    return first[reached].tolist(), int(demos.batch_size[0])


@torch.no_grad()
def policy_solution_steps(run: Path, task: Task, episodes: int, seed: int) -> list[int]:
    """Steps of noiseless episodes of a trained policy until they first meet Eq. 1 (episodes that do)."""
    from tensordict.nn import TensorDictModule
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    from jacta_rl.env import JactaEnv, is_success
    from jacta_rl.policy import load_policy

    policy = load_policy(run)
    config = read_json(run / "summary.json")["config"]
    env = JactaEnv(task, episodes, "cpu", goal_bias=config["goal_bias"], seed=seed)
    actor = TensorDictModule(policy.actor, in_keys=["observation", "goal"], out_keys=["action"])
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        rollout = env.rollout(task.horizon, actor, break_when_any_done=False)
    success = is_success(rollout["next", "reward"])[..., 0]
    reached = success.any(dim=1)
    return (success.int().argmax(dim=1) + 1)[reached].tolist()


def run_lengths(options: Options, episodes: int = 10) -> dict:
    started, tasks, demos25 = _run_setting_units(options, "demos25")
    rows = []
    for task in tasks:
        planner, policy = [], []
        for seed in options.seeds:
            steps, count = planner_solution_steps(plan_folder(task, seed, options))
            planner.append({"seed": seed, "demos": count, "steps": steps})
            run = train_folder(task, demos25, seed, options)
            say(f"{task.name} seed {seed}: {episodes} noiseless episodes of {run}")
            policy.append(
                {"seed": seed, "episodes": episodes, "steps": policy_solution_steps(run, task, episodes, seed)}
            )
        rows.append(
            {
                "task": task.name,
                "planner": planner,
                "policy": policy,
                "planner_mean_steps": mean([mean(p["steps"]) for p in planner]),
                "policy_mean_steps": mean([mean(p["steps"]) for p in policy]),
                "paper": dict(zip(("planner", "policy"), PAPER_LENGTHS[task.name], strict=True))
                if task.name in PAPER_LENGTHS
                else None,
            }
        )
    result = {
        "experiment": "table_lengths",
        "title": "Solution lengths (steps) of the planner and the trained policy",
        "paper": "Appendix C.3.2 Solution length comparison (Table 5, tab:trajlengths)",
        "notes": __doc__,
        **started,
        **finished(),
        "tasks": list(options.tasks),
        "seeds": list(options.seeds),
        "rows": rows,
    }
    lines = ["| Task | Planner (steps) | Policy (steps) | demos / episodes that reach the goal |", "|---|---|---|---|"]
    for row in rows:
        paper = row["paper"] or {}
        reached_demos = sum(len(p["steps"]) for p in row["planner"])
        demos = sum(p["demos"] for p in row["planner"])
        reached_eps = sum(len(p["steps"]) for p in row["policy"])
        eps = sum(p["episodes"] for p in row["policy"])
        planner = _fmt(row["planner_mean_steps"]) + (f" ({paper['planner']})" if paper else "")
        policy = _fmt(row["policy_mean_steps"]) + (f" ({paper['policy']})" if paper else "")
        lines.append(f"| {row['task']} | {planner} | {policy} | {reached_demos}/{demos}, {reached_eps}/{eps} |")
    caption = (
        f"Ours (mean over seeds {list(options.seeds)}), the paper's in brackets. Made by `{result['command']}` "
        f"on {result['date']}, commit {result['git_commit']}."
    )
    _write(options, "table_lengths", result, "\n".join([*lines, "", caption, ""]))
    return result


PAPER_IMITATION_ONLY = {"box_push": (0.10, 0.13)}
"""App. C.3.4: the pre-trained policy alone, success rate mean ± std over ten runs; "for all other tasks, the
success rate was zero"."""


def run_imitation_only(options: Options) -> dict:
    """B13: π_IL pre-trained on a seed's demos (those that reach their goal) and evaluated alone, no RL epoch."""
    started, tasks, il_only = _run_setting_units(options, "il_only")
    rows = []
    for task in tasks:
        per_seed = []
        for seed in options.seeds:
            record = run_record(task, il_only, seed, options)
            steps, count = planner_solution_steps(plan_folder(task, seed, options))  # one per demo that reaches
            per_seed.append({"seed": seed, "demos": count, "demos_reached": len(steps), **record["imitation_only"]})
        success = [r["success_rate"] for r in per_seed]
        rows.append(
            {
                "task": task.name,
                "seeds": per_seed,
                "success_mean_std": mean_std(success),
                "nominal_success_mean": mean([r["success_rate_nominal"] for r in per_seed]),
                "d_d0_mean": mean([r["eval_distance_ratio"] for r in per_seed]),
                "paper": PAPER_IMITATION_ONLY.get(task.name, (0.0, 0.0)) if task.name in PAPER_TIMING else None,
            }
        )
    result = {
        "experiment": "table_imitation",
        "title": "The pre-trained imitation policy π_IL alone (no RL)",
        "paper": "Appendix C.3.4 Pre-training comparison (first paragraph)",
        "notes": run_imitation_only.__doc__,
        **started,
        **finished(),
        "tasks": list(options.tasks),
        "seeds": list(options.seeds),
        "imitation_steps": options.imitation_steps,
        "rows": rows,
    }
    lines = [
        "| Task | π_IL alone: eval success (paper) | nominal start success | eval d/d0 | demos that reach the goal |",
        "|---|---|---|---|---|",
    ]
    for row in rows:
        m, sd = row["success_mean_std"]
        paper = f" ({row['paper'][0]:.2f} ± {row['paper'][1]:.2f})" if row["paper"] else ""
        demos = sum(r["demos_reached"] for r in row["seeds"]), sum(r["demos"] for r in row["seeds"])
        lines.append(
            f"| {row['task']} | {m:.2f} ± {sd:.2f}{paper} | {_fmt(row['nominal_success_mean'], 2)} | "
            f"{_fmt(row['d_d0_mean'], 2)} | {demos[0]}/{demos[1]} |"
        )
    caption = (
        f"Ours on {result['device_name']}: mean ± std over seeds {list(options.seeds)} of the success rate of "
        f"noiseless evaluation episodes (the training's evaluation set), π_IL after {options.imitation_steps} "
        f"pre-training updates on its seed's demos; the paper's over ten runs in brackets. Made by "
        f"`{result['command']}` on {result['date']}, commit {result['git_commit']}."
    )
    _write(options, "table_imitation", result, "\n".join([*lines, "", caption, ""]))
    return result


def _write(options: Options, name: str, result: dict, markdown: str) -> None:
    options.out.mkdir(parents=True, exist_ok=True)
    write_json(options.result_path(name, ".json"), result)
    write_text(options.result_path(name, ".md"), markdown)
    say(markdown)
    say(f"wrote {options.result_path(name, '.json')} and .md")
