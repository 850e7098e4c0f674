"""Learning experiments: Fig. 3 (and its appendix twin), the HER comparison and the demo schedules.

A learning unit is one ``jacta-train`` run of a setting and seed; a setting that learns from
demonstrations uses the demos of that seed's demo-planning unit, one ``jacta-plan`` run of ``n_trees``
trees (every tree's best path is a demo). Pure DDPG and HER use none. Units run one after the other in
this process, or ``--jobs N`` at a time, each in its own process.

The x-axis of the paper's Fig. 3 is "the total actions taken", planner actions included, "for
comparability with the planner" (Sec. 5 B): here the online env steps of the run plus, for settings
that use demos, every node the demo-planning search expanded (one planner action each, all trees, the
roots not counted; the x-axis of Fig. 2 counts the same nodes). Both parts are kept in the result.
"""

from __future__ import annotations

import importlib
import shlex
import shutil
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from benchmarks.paper.options import Options
from benchmarks.paper.planning import node_budget
from benchmarks.paper.store import digest, python_module, run_logged, say
from jacta_warp.files import read_json
from jacta_warp.task import Task

PLAN_LAYOUT = {"n_trees": 16, "batch_per_tree": 8, "max_seconds": 900.0}
"""jacta-plan keys of a demo-planning unit (those of benchmarks/learning_cpu.sh); ``--plan`` overrides."""


@dataclass(frozen=True)
class TrainSetting:
    name: str
    label: str
    keys: dict[str, Any]
    """jacta-train keys (TrainConfig) of the setting."""
    demos: bool
    """Learns from the planner's demonstrations."""
    colour: str
    imitation: bool = False
    """Pre-trains π_IL (``imitation_steps`` from ``--imitation-steps``) and acts with the better of π and π_IL."""


TRAIN_SETTINGS: dict[str, TrainSetting] = {
    s.name: s
    for s in (
        TrainSetting("demos25", "demos 25 %", {"demo_strategy": "fixed", "demo_ratio": 0.25}, True, "tab:blue"),
        # the demonstration-ratio ablation (App. C.3.4): pure DDPG is ratio 0, demos100 pure offline RL
        *(
            TrainSetting(f"demos{p}", f"demos {p} %", {"demo_strategy": "fixed", "demo_ratio": p / 100}, True, colour)
            for p, colour in ((10, "lightskyblue"), (50, "steelblue"), (75, "midnightblue"), (100, "darkcyan"))
        ),
        # the paper's pre-training settings (Sec. 4.2): (1) π_IL alone pre-trained, (2) π_IL and the critic,
        # (3) both and demos 25 % in the buffer; in each the better of π and π_IL under the critic acts
        TrainSetting(
            "il_policy",
            "π_IL pre-trained (1)",
            {"demo_strategy": "none", "pretrain_critic": False},
            True,
            "orange",
            imitation=True,
        ),
        TrainSetting("imitation", "imitation pre-training", {"demo_strategy": "none"}, True, "tab:red", imitation=True),
        TrainSetting(
            "il_demos25",
            "π_IL and critic pre-trained, demos 25 % (3)",
            {"demo_strategy": "fixed", "demo_ratio": 0.25},
            True,
            "magenta",
            imitation=True,
        ),
        # no epoch: π_IL and the critic pre-trained, then π_IL evaluated alone (summary.json: imitation_only)
        TrainSetting("il_only", "π_IL alone", {"demo_strategy": "none", "epochs": 0}, True, "grey", imitation=True),
        TrainSetting("ddpg", "pure DDPG", {"demo_strategy": "none"}, False, "black"),
        TrainSetting("her50", "HER 50 %", {"demo_strategy": "none", "her_fraction": 0.5}, False, "yellowgreen"),
        TrainSetting("her80", "HER 80 %", {"demo_strategy": "none", "her_fraction": 0.8}, False, "darkgreen"),
        TrainSetting(
            "decreasing", "decreasing ratio", {"demo_strategy": "decreasing", "demo_ratio": 0.25}, True, "navy"
        ),
        TrainSetting("initial", "first epoch only", {"demo_strategy": "initial"}, True, "purple"),
    )
}


@dataclass(frozen=True)
class LearningExperiment:
    name: str
    title: str
    paper: str
    settings: tuple[str, ...]


EXPERIMENTS: dict[str, LearningExperiment] = {
    e.name: e
    for e in (
        LearningExperiment(
            "fig3",
            "Learning progress: demos in the replay buffer (25 %), imitation pre-training, pure DDPG",
            "Fig. 3 (fig:overall_comp) and Appendix C.3.1 (fig:additional_comp)",
            ("demos25", "imitation", "ddpg"),
        ),
        LearningExperiment(
            "her",
            "Hindsight experience replay (50 %, 80 %) against demos 25 % and pure DDPG",
            "Appendix C.3.4 HER comparison (fig:her_comp)",
            ("demos25", "her50", "her80", "ddpg"),
        ),
        LearningExperiment(
            "demo_ratio",
            "Demonstration ratio in the replay buffer: 0 (pure DDPG), 10, 25, 50, 75 and 100 % (pure offline)",
            "Appendix C.3.4 Demonstration ratio (fig:demo_ratio_comp)",
            ("ddpg", "demos10", "demos25", "demos50", "demos75", "demos100"),
        ),
        LearningExperiment(
            "pretraining",
            "Pre-training settings: (1) π_IL, (2) π_IL and critic, (3) both and demos 25 %, against demos 25 %",
            "Appendix C.3.4 Pre-training comparison (fig:il_comp)",
            ("il_policy", "imitation", "il_demos25", "demos25", "ddpg"),
        ),
        LearningExperiment(
            "demo_schedule",
            "Demo schedules: fixed ratio 25 %, ratio decreasing with success, first epoch only",
            "Appendix C.3.4 Demonstration inclusion comparison (fig:demo_comp)",
            ("demos25", "decreasing", "initial"),
        ),
    )
}


def cli_args(keys: dict[str, Any]) -> list[str]:
    """``key=value`` arguments of jacta-plan / jacta-train (values as YAML scalars)."""
    out = []
    for key, value in keys.items():
        text = ("true" if value else "false") if isinstance(value, bool) else str(value)
        out.append(f"{key}={text}")
    return out


def plan_keys(task: Task, seed: int, options: Options) -> dict[str, Any]:
    nodes = node_budget(task.name, options.nodes)
    return {
        "device": options.device,
        **PLAN_LAYOUT,
        "max_nodes": nodes,
        "capacity": nodes,
        "seed": seed,
        **options.plan,
    }


def plan_folder(task: Task, seed: int, options: Options) -> Path:
    key = digest({"task": task.digest, "keys": plan_keys(task, seed, options)})
    return options.runs / "plan" / task.name / f"s{seed}-{key}"


def train_keys(task: Task, setting: TrainSetting, seed: int, options: Options) -> dict[str, Any]:
    """jacta-train keys of a unit: device and seed, ``--epochs``, the setting's own keys (il_only's
    epochs=0 wins over ``--epochs``), ``--imitation-steps`` for settings that pre-train, then ``--train``."""
    keys: dict[str, Any] = {"device": options.device, "seed": seed}
    if options.epochs is not None:
        keys["epochs"] = options.epochs
    keys.update(setting.keys)
    if setting.imitation:
        keys["imitation_steps"] = options.imitation_steps
    return {**keys, **options.train}


def train_folder(task: Task, setting: TrainSetting, seed: int, options: Options) -> Path:
    demos = plan_folder(task, seed, options).name if setting.demos else None
    key = digest({"task": task.digest, "keys": train_keys(task, setting, seed, options), "demos": demos})
    return options.runs / "train" / task.name / f"{setting.name}-s{seed}-{key}"


def _run_unit(module: str, argv: list[str], folder: Path, what: str, logged: bool) -> None:
    """Run ``module``'s command line (jacta-plan or jacta-train) into ``folder`` unless its summary.json
    (written last) is there: in this process, or (``logged``, several units at once) in its own process
    with its output in ``<folder>.log``."""
    if (folder / "summary.json").is_file():
        say(f"{what}: done before ({folder})")
        return
    shutil.rmtree(folder, ignore_errors=True)  # an unfinished run starts over
    folder.parent.mkdir(parents=True, exist_ok=True)
    if logged:
        log = folder.with_name(folder.name + ".log")
        say(f"{what}: running (output in {log})")
        run_logged([*python_module(module), *argv], log)
    else:
        say(f"{what}: running {module} {shlex.join(argv)}")
        if importlib.import_module(module).main(argv) != 0:
            raise SystemExit(f"{what} failed: python -m {module} {shlex.join(argv)}")
    say(f"{what}: finished ({folder})")


def ensure_plan(task: Task, seed: int, options: Options, position: str, logged: bool) -> Path:
    folder = plan_folder(task, seed, options)
    quiet = logged or options.quiet
    argv = [
        f"task={task.name}",
        *cli_args(plan_keys(task, seed, options)),
        f"quiet={'true' if quiet else 'false'}",
        "render=false",
        f"out={folder}",
    ]
    _run_unit("jacta_warp.cli.plan", argv, folder, f"{position} {task.name} demo planning seed {seed}", logged)
    return folder


def ensure_train(task: Task, setting: TrainSetting, seed: int, options: Options, position: str, logged: bool) -> Path:
    folder = train_folder(task, setting, seed, options)
    keys = train_keys(task, setting, seed, options)
    if setting.demos:
        keys["demos"] = str(plan_folder(task, seed, options) / "demos")
    quiet = logged or options.quiet
    argv = [
        f"task={task.name}",
        *cli_args(keys),
        f"quiet={'true' if quiet else 'false'}",
        f"out={folder}",
    ]
    _run_unit("jacta_rl.cli", argv, folder, f"{position} {task.name} {setting.name} seed {seed}", logged)
    return folder


def run_units(tasks: list[Task], settings: list[TrainSetting], options: Options) -> None:
    """Every demo-planning unit the settings need, then every training unit, ``options.jobs`` at a time."""
    logged = options.jobs > 1
    plans = [(t, s) for t in tasks for s in options.seeds] if any(x.demos for x in settings) else []
    trains = [(t, x, s) for t in tasks for x in settings for s in options.seeds]
    with ThreadPoolExecutor(max_workers=options.jobs) as pool:
        list(
            pool.map(
                lambda i: ensure_plan(*plans[i], options, f"[plan {i + 1}/{len(plans)}]", logged), range(len(plans))
            )
        )
        list(
            pool.map(
                lambda i: ensure_train(*trains[i], options, f"[train {i + 1}/{len(trains)}]", logged),
                range(len(trains)),
            )
        )


def total_actions(row: dict, planner_actions: int) -> float:
    """Actions taken up to a metrics row: the online env steps (``env_steps``: every step the training envs
    simulated, docs/learning.md) plus the planner's node expansions behind the run's demos."""
    return float(row["env_steps"]) + planner_actions


def run_record(task: Task, setting: TrainSetting, seed: int, options: Options) -> dict:
    """One finished training unit: its config and per-epoch history, with the total actions per epoch."""
    folder = train_folder(task, setting, seed, options)
    summary = read_json(folder / "summary.json")
    history = summary["history"]
    planner_actions = 0
    plan = None
    if setting.demos:
        plan = plan_folder(task, seed, options)
        planner_actions = sum(n - 1 for n in read_json(plan / "summary.json")["nodes"])  # every tree's root is given
    return {
        "task": task.name,
        "setting": setting.name,
        "seed": seed,
        "folder": str(folder),
        "plan_folder": str(plan) if plan else None,
        "config": summary["config"],
        "planner_actions": planner_actions,
        "history": history,
        "imitation_only": summary.get("imitation_only"),
        "actions": [total_actions(row, planner_actions) for row in history],
        "success_rate": [row["success_rate"] for row in history],
        "eval_distance_ratio": [row.get("eval_distance_ratio") for row in history],
        "training_seconds": sum(row["seconds"] for row in history),
    }


def median_or_none(values: list[float | None]) -> float | None:
    """Median over runs counting a run that never got there as infinite; None when that is the median."""
    if not values:
        return None
    ordered = sorted(float("inf") if v is None else v for v in values)
    n = len(ordered)
    median = ordered[n // 2] if n % 2 else (ordered[n // 2 - 1] + ordered[n // 2]) / 2
    return None if median == float("inf") else median


def summarise(records: list[dict]) -> dict:
    """Per task and setting: runs, how many reached eval success 1.0 (training stops there), the median
    total actions to it, every run's final success rate and d/d0, and every run's mean eval success over its
    epochs (the demonstration-ratio ablation's measure; a run that stopped early, at success 1.0, holds its last
    value up to the longest run of the setting, as in the figures)."""
    out: dict[str, dict] = {}
    longest: dict[tuple[str, str], int] = {}
    for r in records:
        key = (r["task"], r["setting"])
        longest[key] = max(longest.get(key, 0), len(r["success_rate"]))
    for r in records:
        entry = out.setdefault(r["task"], {}).setdefault(
            r["setting"],
            {
                "runs": 0,
                "solved": 0,
                "actions_to_success": [],
                "final_success": [],
                "final_d_d0": [],
                "mean_success_over_training": [],
            },
        )
        epochs = longest[(r["task"], r["setting"])]
        success = r["success_rate"]
        held = success + success[-1:] * (epochs - len(success))
        entry["mean_success_over_training"].append(sum(held) / epochs if held else None)
        first = next((a for a, s in zip(r["actions"], r["success_rate"], strict=True) if s >= 1.0), None)
        entry["runs"] += 1
        entry["solved"] += first is not None
        entry["actions_to_success"].append(first)
        entry["final_success"].append(r["success_rate"][-1] if r["success_rate"] else None)
        entry["final_d_d0"].append(r["eval_distance_ratio"][-1] if r["eval_distance_ratio"] else None)
    for per_task in out.values():
        for entry in per_task.values():
            entry["median_actions_to_success"] = median_or_none(entry["actions_to_success"])
    return out
