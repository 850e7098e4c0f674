"""Planner experiments: Fig. 2 (and its appendix twin) and the Appendix C ablations.

Every unit is one search of one tree (``n_trees=1``, ``seed`` = the unit's seed) grown to the node
budget, so a seed is an independent search and the five seeds of the paper are five units. Search
progress is the paper's 1 - d(best node, task goal) / d(start, task goal) (Sec. 5 A), the planner's own
``Search.progress``. A unit stores its progress trace as the points where the best node improved (the
curve is a step function of the node count, so these points are the whole curve).

The ablations measure, as the paper does, the average closeness to the goal over the whole search:
the mean of the progress over node counts 1 .. budget (``mean_progress``). A search stops early once
its progress reaches ``progress_threshold`` (0.99); its final progress then counts for the rest of the
budget (its true progress stays between that and 1, so the mean is exact to within 0.01).

How the paper's sequential search maps onto ours: the paper extends one chain at a time and updates
β and n_e after every extension (Alg. 2). Here a tree runs ``batch_per_tree`` chains at once and the
updates are batched per tree (jacta_warp.planner.search). With ``batch_per_tree=1`` one chain runs at a
time and the updates are those of Alg. 2 one by one, so the ablations default to it; Fig. 2 uses the
planner's usual layout of 8 chains per tree (benchmarks/planner_cpu_acceptance.sh). Fixed β and fixed
n_e mean the same in both layouts; only the varying baselines differ in when their updates happen.
"""

from __future__ import annotations

import functools
import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import torch

from benchmarks.paper.store import digest, git_commit, now, say
from jacta_warp.cli.plan import solution_progress, time_to_solution
from jacta_warp.files import read_json, write_json
from jacta_warp.planner.config import PlannerConfig, config_dict, load_planner_config
from jacta_warp.planner.search import Search
from jacta_warp.provenance import device_name
from jacta_warp.sim import warp_quietly
from jacta_warp.task import Task, load_task

NODES = {"box_push": 2000, "box_push_2d": 4000, "planar_hand": 12000, "floating_hand": 6000}
"""Default node budget per tree (and per demo-planning tree): the budgets of the committed CPU planner and
learning runs (benchmarks/planner_cpu_acceptance.sh, benchmarks/learning_cpu.sh); ``--nodes`` overrides."""
FALLBACK_NODES = 4000
"""Budget of a task not in ``NODES``."""


@dataclass(frozen=True)
class Setting:
    """One configuration of an experiment."""

    label: str
    overrides: dict[str, Any] = field(default_factory=dict)
    """PlannerConfig keys this setting sets."""
    baseline: bool = False
    """The paper's reference setting (drawn black): the planner's own choice, or random actions only."""
    reference: bool = False
    """An extra setting the paper does not draw (drawn grey)."""
    point: tuple[float, ...] = ()
    """Coordinates in a heat map (proximity scale, reachability scale)."""


@dataclass(frozen=True)
class PlannerExperiment:
    name: str
    title: str
    paper: str
    """Where the paper shows it."""
    form: Literal["curves", "bars", "heatmap"]
    settings: Callable[[list[str], int], list[Setting]]
    """(values, extensions in the budget) -> settings."""
    default_values: tuple[str, ...] = ()
    batch_per_tree: int = 1
    base: dict[str, Any] = field(default_factory=dict)
    """PlannerConfig keys every unit of the experiment sets (before ``--planner`` and the setting's)."""
    nodes: int | None = None
    """A node budget for every task (else ``NODES``)."""
    x_label: str = ""


def _progress(values: list[str], extensions: int) -> list[Setting]:
    """The planner as jacta-plan runs it (configs/planner.yaml, 8 chains per tree)."""
    return [Setting("planner", baseline=True)]


def _horizons(values: list[str], extensions: int) -> list[Setting]:
    """Every chain takes exactly n_e extensions (``fixed_extension_horizon``), against the varying n_e of
    Alg. 2 (1 <= n_e <= n_e,max = 10). A fixed n_e is the paper's in any layout; with several chains per
    tree the varying one is updated per tree as the chains end (see the module docstring)."""
    fixed = [Setting(f"n_e={int(v)}", {"fixed_extension_horizon": int(v)}) for v in values]
    return [*fixed, Setting("varying", baseline=True)]


def _betas(values: list[str], extensions: int) -> list[Setting]:
    """A fixed Pareto exponent (β_min = β_max = β) against the varying β in [β_min, β_max] = [0.2, 1.2]
    of Alg. 2. With several chains per tree, all of a tick's selections use the tree's current β; a fixed
    β is the paper's in any layout."""
    fixed = [Setting(f"β={float(v):g}", {"beta_min": float(v), "beta_max": float(v)}) for v in values]
    return [*fixed, Setting("varying", baseline=True)]


def _sub_goals(values: list[str], extensions: int) -> list[Setting]:
    """g goals in turn with extensions // g extensions each (900 / g of 900 in the paper). Extensions are
    nodes added to the tree over all its chains (``goal_switch_after=extensions``); goals are checked
    for a switch once per tick, so with several chains per tree a goal can get a few extensions more;
    with the default single chain the count is exact. Sub-goals are sampled uniformly in the state box
    (b_g = 0, the paper's Table 2). Our search starts on the task goal and returns to it after its
    n_goals-th switch, so n_goals = g - 1 makes the first and the g-th goal the task goal and the g - 2
    between them sampled ones (the paper's worker samples all but the last)."""
    out = []
    for v in values:
        goals = int(v)
        per_goal = max(extensions // goals, 1)
        out.append(Setting(f"{goals}/{per_goal}", {"n_goals": max(goals - 1, 1), "iterations_per_goal": per_goal}))
    return out


ACTION_LETTERS = {"r": 0, "p": 2, "g": 3}
"""Action types the paper's combinations name: random, proximity, goal-directed (continuation, index 1,
is in none of them)."""


def _action_types(values: list[str], extensions: int) -> list[Setting]:
    """Each combination gives its named types weight 1 and the others 0; ``task`` is the task's own p_a
    (continuation included), an extra reference the paper does not draw."""
    out = []
    for v in values:
        if v == "task":
            out.append(Setting("task p_a", reference=True))
            continue
        if not v or any(c not in ACTION_LETTERS for c in v):
            raise SystemExit(f"--values: action types are combinations of r, p, g (or 'task'), got {v!r}")
        weights = [0.0] * 4
        for c in v:
            weights[ACTION_LETTERS[c]] = 1.0
        out.append(Setting(v, {"action_distribution": weights}, baseline=v == "r"))
    return out


def _reward_scales(values: list[str], extensions: int) -> list[Setting]:
    scales = [float(v) for v in values]
    return [
        Setting(
            f"p×{p:g} m×{m:g}", {"proximity_scale": p, "reachability_scale": m}, baseline=p == m == 1.0, point=(p, m)
        )
        for p in scales
        for m in scales
    ]


EXPERIMENTS: dict[str, PlannerExperiment] = {
    e.name: e
    for e in (
        PlannerExperiment(
            "fig2",
            "Search progress of the best node versus nodes in the tree",
            "Fig. 2 (fig:planner_results) and Appendix C.2.1 (fig:planner_results_additional)",
            "curves",
            _progress,
            batch_per_tree=8,
            x_label="nodes in the tree",
        ),
        PlannerExperiment(
            "ablation_horizon",
            "Fixed extension horizons versus the varying one",
            "Appendix C.2.3 Extension horizon (fig:extension_horizon_ablation)",
            "bars",
            _horizons,
            ("1", "2", "3", "5", "7", "10"),
            x_label="extension horizon n_e",
        ),
        PlannerExperiment(
            "ablation_beta",
            "Fixed Pareto exponents β versus the varying range [β_min, β_max]",
            "Appendix C.2.3 Pareto distribution exponent (fig:pareto_ablation)",
            "bars",
            _betas,
            ("0.05", "0.1", "0.2", "0.5", "1", "2"),
            x_label="Pareto exponent β",
        ),
        PlannerExperiment(
            "ablation_subgoals",
            "Sub-goal ratio: goals / extensions per goal at 900 extensions in total",
            "Appendix C.2.3 Sub-goal ratio (fig:subgoal_ratio_ablation)",
            "bars",
            _sub_goals,
            ("1", "3", "10", "30", "90", "300", "900"),
            # sampled sub-goals need b_g < 1 (the paper's Table 2 value 0); goals switch by extensions
            base={"goal_bias": 0.0, "goal_switch_after": "extensions"},
            nodes=901,
            x_label="goals / extensions per goal",
        ),
        PlannerExperiment(
            "ablation_actions",
            "Combinations of action types (r random, p proximity, g goal-directed)",
            "Appendix C.2.3 Action types (fig:action_dist_ablation)",
            "bars",
            _action_types,
            ("g", "rg", "rpg", "rp", "p", "pg", "r"),
            x_label="action types",
        ),
        PlannerExperiment(
            "ablation_rewards",
            "Proximity × reachability reward scaling (factors on the task's Q_p and q_m)",
            "Appendix C.2.3 Proximity and reachability reward scaling (fig:reward_ablation)",
            "heatmap",
            _reward_scales,
            ("0", "0.1", "1", "10", "100"),
        ),
    )
}


def node_budget(task: str, nodes: dict[str, int] | int | None, fixed: int | None = None) -> int:
    """Nodes per tree (root included) for ``task``: ``--nodes`` (one number or per task), else an
    experiment's own budget ``fixed``, else ``NODES``."""
    if isinstance(nodes, int):
        return nodes
    if isinstance(nodes, dict) and task in nodes:
        return nodes[task]
    return fixed or NODES.get(task, FALLBACK_NODES)


def mean_progress(nodes: list[int], progress: list[float], budget: int) -> float:
    """Average of the step curve progress(n), n = 1 .. budget: the progress of the last trace point with
    at most n nodes, 0 before the first (the root alone), the last one after the search stopped."""
    total, last_n, last_p = 0.0, 1, 0.0
    for n, p in zip(nodes, progress, strict=True):
        n = min(max(n, last_n), budget + 1)
        total += last_p * (n - last_n)
        last_n, last_p = n, p
    total += last_p * (budget + 1 - last_n)
    return total / budget


def improvement_trace(history: list) -> dict[str, list]:
    """The points of a one-tree search history (tick, seconds, [nodes], [progress]) where progress changed,
    and the last one: the whole step curve of progress versus nodes."""
    nodes, progress, seconds = [], [], []
    for i, (_, sec, n, p) in enumerate(history):
        if not progress or p[0] != progress[-1] or i == len(history) - 1:
            nodes.append(int(n[0]))
            progress.append(float(p[0]))
            seconds.append(float(sec))
    return {"nodes": nodes, "progress": progress, "seconds": seconds}


def run_search_unit(task: Task, config: PlannerConfig, path: Path, label: str, show_progress: bool) -> dict:
    """One search to its budget; the unit record is written to ``path`` (write, then rename)."""
    started = {"date": now(), "git_commit": git_commit(), "load_average_at_start": os.getloadavg()[0]}
    search = Search(task, config)
    status = search.run(progress_bar=show_progress)
    solved = time_to_solution(search.history, solution_progress(task))[0]
    record = {
        "task": task.name,
        "task_digest": task.digest,
        **started,
        "device_name": device_name(search.device),
        "setting": label,
        "seed": config.seed,
        "config": config_dict(config),
        "trace": improvement_trace(search.history),
        "nodes": int(status.nodes[0]),
        "final_progress": float(status.progress[0]),
        "search_seconds": search.seconds,
        "stop_reason": status.reason,
        "time_to_solution": solved,
        "solution_progress": solution_progress(task),
        "goal_action_fallbacks": int(search.goal_action_fallbacks[0]),
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    write_json(path, record)
    return record


def search_unit(
    task: Task, overrides: dict[str, Any], label: str, runs: Path, show_progress: bool, position: str
) -> dict:
    """The unit of ``overrides`` (complete PlannerConfig keys): read if already run, else searched now."""
    config = load_planner_config(overrides)
    key = digest({"task": task.digest, "config": config_dict(config)})
    path = runs / "planner" / task.name / f"{key}.json"
    if path.is_file():
        record = read_json(path)
        say(f"{position} {task.name} {label} seed {config.seed}: done before ({path})")
        return record
    say(f"{position} {task.name} {label} seed {config.seed}: searching {config.max_nodes} nodes")
    record = run_search_unit(task, config, path, label, show_progress)
    say(
        f"{position} {task.name} {label} seed {config.seed}: progress {record['final_progress']:.3f} after "
        f"{record['nodes']} nodes, {record['search_seconds']:.1f} s ({record['stop_reason']})"
    )
    return record


@functools.cache
def _task(name: str) -> Task:
    return load_task(name)


def named_search_unit(
    task: str, overrides: dict[str, Any], label: str, runs: Path, show_progress: bool, position: str
) -> dict:
    """``search_unit`` of a task given by name (loaded once per process): what ``--jobs`` workers run."""
    return search_unit(_task(task), overrides, label, runs, show_progress, position)


def quiet_worker() -> None:
    """A ``--jobs`` worker process: warp without its banner, torch on one thread."""
    warp_quietly()
    torch.set_num_threads(1)


def unit_overrides(
    experiment: PlannerExperiment,
    setting: Setting,
    seed: int,
    budget: int,
    device: str,
    batch_per_tree: int | None,
    planner: dict[str, Any],
) -> dict[str, Any]:
    """PlannerConfig keys of one unit: layout and budget, the experiment's keys, ``--planner``, the setting's."""
    return {
        "device": device,
        "n_trees": 1,
        "batch_per_tree": batch_per_tree or experiment.batch_per_tree,
        "max_nodes": budget,
        "capacity": budget,
        "max_seconds": 1e9,  # the node budget ends a unit, not the clock
        "seed": seed,
        **experiment.base,
        **planner,
        **setting.overrides,
    }


def summarise(units: list[dict], budgets: dict[str, int]) -> dict:
    """Per task and setting: mean progress over the search of every seed, its mean and standard deviation
    over seeds, and the final progress of every seed."""
    out: dict[str, dict] = {}
    for u in units:
        task, rec = u["task"], u["record"]
        mean = mean_progress(rec["trace"]["nodes"], rec["trace"]["progress"], budgets[task])
        entry = out.setdefault(task, {}).setdefault(u["setting"], {"mean_progress": [], "final_progress": []})
        entry["mean_progress"].append(mean)
        entry["final_progress"].append(rec["final_progress"])
        solved = rec["time_to_solution"]
        entry.setdefault("seconds_to_solution", []).append(solved["seconds"] if solved else None)
    for per_task in out.values():
        for entry in per_task.values():
            entry["mean"], entry["std"] = mean_std(entry["mean_progress"])
    return out


def mean_std(values: list[float]) -> tuple[float, float]:
    """Mean and population standard deviation (over seeds)."""
    mu = sum(values) / len(values)
    return mu, math.sqrt(sum((v - mu) ** 2 for v in values) / len(values))
