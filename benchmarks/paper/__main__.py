"""``python -m benchmarks.paper <experiment> [options]``: see benchmarks/paper/__init__.py."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

import torch

import benchmarks.paper as package
from benchmarks.paper import learning, planning, runner, tables
from benchmarks.paper.options import DEFAULT_TASKS, Options
from jacta_warp.config import ConfigError, parse
from jacta_warp.planner.config import PlannerConfig, load_planner_config, parse_overrides
from jacta_warp.sim import warp_quietly
from jacta_warp.task import load_task

TABLES = {
    "table_timing": tables.run_timing,
    "table_lengths": tables.run_lengths,
    "table_imitation": tables.run_imitation_only,
}
NAMES = [*planning.EXPERIMENTS, *learning.EXPERIMENTS, *TABLES]
PLAN_ONLY_KEYS = {"quiet", "render", "out", "resume"}


def _first_repeat(items: list[str]) -> str | None:
    """The first item of ``items`` that an earlier one equals, else None."""
    seen: set[str] = set()
    for item in items:
        if item in seen:
            return item
        seen.add(item)
    return None


def _nodes(text: str) -> int | dict[str, int]:
    """``2000`` or ``box_push=2000,planar_hand=12000`` (each task once)."""
    try:
        if "=" not in text:
            return int(text)
        pairs = [(k.strip(), int(v)) for k, v in (item.split("=", 1) for item in text.split(","))]
    except ValueError as err:
        raise argparse.ArgumentTypeError(f"expected N or task=N,task=N, got {text!r}") from err
    twice = _first_repeat([task for task, _ in pairs])
    if twice is not None:
        raise argparse.ArgumentTypeError(f"{twice} is given two budgets in {text!r}")
    return dict(pairs)


def _keys(items: list[str], option: str) -> dict[str, Any]:
    try:
        return parse_overrides(items)
    except ConfigError as err:
        raise SystemExit(f"{option}: {err}") from err


def parse_args(argv: list[str]) -> tuple[str, Options]:
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.paper", description=package.__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    parser.add_argument("experiment", choices=NAMES)
    parser.add_argument("--tasks", default=",".join(DEFAULT_TASKS), help="comma-separated task names")
    parser.add_argument("--seeds", type=int, default=5, help="seeds 0 .. N-1 (default 5, as in the paper)")
    parser.add_argument("--device", default="cpu", help="cpu, cuda or auto (default cpu)")
    parser.add_argument("--nodes", type=_nodes, help="node budget per tree: N, or task=N,task=N")
    parser.add_argument("--batch-per-tree", type=int, help="chains per tree of planner units (fig2: 8, ablations: 1)")
    parser.add_argument("--values", help="comma-separated values the experiment varies, or learning settings")
    parser.add_argument(
        "--planner", nargs="*", default=[], metavar="KEY=VALUE", help="PlannerConfig keys, every search"
    )
    parser.add_argument("--plan", nargs="*", default=[], metavar="KEY=VALUE", help="jacta-plan keys, demo planning")
    parser.add_argument("--train", nargs="*", default=[], metavar="KEY=VALUE", help="jacta-train keys, every training")
    parser.add_argument("--epochs", type=int, help="jacta-train epochs (default: the task's, paper Table 4)")
    parser.add_argument("--imitation-steps", type=int, default=2000, help="pre-training updates of 'imitation'")
    parser.add_argument(
        "--jobs", type=int, default=1, help="units at once, each in its own process (2 on a 2-core CPU)"
    )
    parser.add_argument("--runs", type=Path, default=Path("runs/paper"), help="unit folder (default runs/paper)")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/paper"), help="results folder")
    parser.add_argument("--tag", help="result file suffix (default: the device type)")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    args = parser.parse_args(argv)
    _check_counts(parser, args)
    planner, plan, train = _keys(args.planner, "--planner"), _keys(args.plan, "--plan"), _keys(args.train, "--train")
    _check_keys(planner, plan, train)
    options = Options(
        argv=list(argv),
        tasks=tuple(t for t in args.tasks.split(",") if t),
        seeds=tuple(range(args.seeds)),
        device=args.device,
        nodes=args.nodes,
        batch_per_tree=args.batch_per_tree,
        values=tuple(v for v in args.values.split(",") if v) if args.values else None,
        planner=planner,
        plan=plan,
        train=train,
        epochs=args.epochs,
        imitation_steps=args.imitation_steps,
        jobs=args.jobs,
        runs=args.runs,
        out=args.out,
        tag=args.tag,
        quiet=args.quiet,
    )
    _check_tasks_and_values(args.experiment, options)
    return args.experiment, options


def _check_counts(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Counts that cannot be negative or zero fail here, before any unit runs."""
    for option, value, least in (
        ("--seeds", args.seeds, 1),
        ("--jobs", args.jobs, 1),
        ("--batch-per-tree", args.batch_per_tree, 1),
        ("--epochs", args.epochs, 1),
        ("--imitation-steps", args.imitation_steps, 0),
    ):
        if value is not None and value < least:
            parser.error(f"{option} must be >= {least}, got {value}")
    budgets = args.nodes.values() if isinstance(args.nodes, dict) else [] if args.nodes is None else [args.nodes]
    if any(n < 2 for n in budgets):
        parser.error(f"--nodes: a budget counts the root, so it must be >= 2, got {args.nodes}")


def _check_tasks_and_values(experiment: str, options: Options) -> None:
    """Unknown or repeated tasks, per-task budgets for tasks not run, values an experiment cannot read or does not
    vary, and a device or result tag that could not be used fail here."""
    if not options.tasks:
        raise SystemExit("--tasks: no task given")
    twice = _first_repeat(list(options.tasks))
    if twice is not None:  # its units would count twice in every mean and spread
        raise SystemExit(f"--tasks: {twice} is given twice")
    try:
        options.torch_device  # noqa: B018 (resolving it checks it)
    except ValueError as err:
        raise SystemExit(f"--device: {err}") from err
    if options.tag is not None and (not options.tag or any(c in options.tag for c in "/\\\0")):
        raise SystemExit(f"--tag {options.tag!r}: a result file suffix, without path separators")
    for name in options.tasks:
        try:
            load_task(name)
        except (ValueError, ConfigError) as err:
            raise SystemExit(f"--tasks: {err}") from err
    if isinstance(options.nodes, dict) and (extra := sorted(set(options.nodes) - set(options.tasks))):
        raise SystemExit(f"--nodes: budget for {extra[0]}, which is not in --tasks ({', '.join(options.tasks)})")
    if experiment in TABLES and options.values:
        raise SystemExit(f"--values: {experiment} varies nothing (it reads the units of its own settings)")
    if experiment in planning.EXPERIMENTS and options.values:
        if not planning.EXPERIMENTS[experiment].default_values:
            raise SystemExit(f"--values: {experiment} varies nothing (it runs the planner as jacta-plan does)")
        _check_planner_values(planning.EXPERIMENTS[experiment], options)


def _check_planner_values(experiment: planning.PlannerExperiment, options: Options) -> None:
    """Each setting ``--values`` names, as the config its units would run (``planning.unit_overrides``)."""
    for task in options.tasks:
        budget = planning.node_budget(task, options.nodes, experiment.nodes)
        try:
            settings = experiment.settings(list(options.values), budget - 1)
        except ValueError as err:
            raise SystemExit(f"--values: {experiment.name} cannot read {','.join(options.values)}: {err}") from err
        for setting in settings:
            keys = planning.unit_overrides(
                experiment, setting, 0, budget, options.device, options.batch_per_tree, options.planner
            )
            try:
                load_planner_config(keys)
            except ConfigError as err:
                raise SystemExit(f"--values: setting {setting.label}: {err}") from err


def _check_keys(planner: dict, plan: dict, train: dict) -> None:
    """Fail before any unit runs on a key that jacta-plan, jacta-train or PlannerConfig would refuse."""
    from jacta_rl.train import TrainConfig

    fields = set(PlannerConfig.__dataclass_fields__)
    for option, keys in (("--planner", planner), ("--plan", plan)):
        bad = sorted(set(keys) - fields - (PLAN_ONLY_KEYS if option == "--plan" else set()))
        if bad:
            raise SystemExit(f"{option}: unknown key {bad[0]} (PlannerConfig keys: see jacta_warp/planner/config.py)")
    try:
        load_planner_config(planner)
        load_planner_config({k: v for k, v in plan.items() if k not in PLAN_ONLY_KEYS})
        parse(TrainConfig, train, "--train")
    except ConfigError as err:
        raise SystemExit(str(err)) from err


def main(argv: list[str] | None = None) -> dict:
    argv = list(sys.argv[1:] if argv is None else argv)
    name, options = parse_args(argv)
    warp_quietly()
    torch.set_num_threads(int(os.environ.get("OMP_NUM_THREADS", "1")))  # 2-core machines: leave a core to warp
    if name in planning.EXPERIMENTS:
        return runner.run_planner_experiment(planning.EXPERIMENTS[name], options)
    if name in learning.EXPERIMENTS:
        return runner.run_learning_experiment(learning.EXPERIMENTS[name], options)
    return TABLES[name](options)


if __name__ == "__main__":
    main()
