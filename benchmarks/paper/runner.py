"""Run a figure experiment: its units (resumable), then its JSON and PNG under the results folder."""

from __future__ import annotations

import multiprocessing
from concurrent.futures import ProcessPoolExecutor

from benchmarks.paper import figures, learning, planning
from benchmarks.paper.options import Options
from benchmarks.paper.store import finished, provenance, say
from jacta_warp.files import write_json
from jacta_warp.task import load_task

PLOTS = {"curves": figures.progress_curves, "bars": figures.setting_bars, "heatmap": figures.reward_heatmap}


def run_planner_experiment(experiment: planning.PlannerExperiment, options: Options) -> dict:
    """Every (task, setting, seed) search unit of ``experiment``, then the result files."""
    started = provenance(options.argv, options.torch_device)
    tasks = [load_task(name) for name in options.tasks]
    values = list(options.values or experiment.default_values)
    budgets = {t.name: planning.node_budget(t.name, options.nodes, experiment.nodes) for t in tasks}
    plan = [
        (task, setting, seed)
        for task in tasks
        for setting in experiment.settings(values, budgets[task.name] - 1)
        for seed in options.seeds
    ]
    calls = [
        (
            task.name,
            planning.unit_overrides(
                experiment, setting, seed, budgets[task.name], options.device, options.batch_per_tree, options.planner
            ),
            setting.label,
            options.runs,
            not options.quiet and options.jobs == 1,
            f"[{experiment.name} {i + 1}/{len(plan)}]",
        )
        for i, (task, setting, seed) in enumerate(plan)
    ]
    if options.jobs > 1:  # warp's CPU kernels use one thread: one search process per core
        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(options.jobs, mp_context=context, initializer=planning.quiet_worker) as pool:
            records = list(pool.map(planning.named_search_unit, *zip(*calls, strict=True)))
    else:
        records = [planning.named_search_unit(*call) for call in calls]
    units = [
        {"task": task.name, "setting": setting.label, "seed": seed, "record": record}
        for (task, setting, seed), record in zip(plan, records, strict=True)
    ]
    settings = experiment.settings(values, budgets[tasks[0].name] - 1) if tasks else []
    result = {
        "experiment": experiment.name,
        "title": experiment.title,
        "paper": experiment.paper,
        "notes": "\n\n".join(d for d in (planning.__doc__, experiment.settings.__doc__) if d),
        "metric": "mean over node counts 1..budget of the best node's search progress (planning.mean_progress)",
        **started,
        **finished(),
        "tasks": list(options.tasks),
        "seeds": list(options.seeds),
        "budgets": budgets,
        "batch_per_tree": options.batch_per_tree or experiment.batch_per_tree,
        "x_label": experiment.x_label,
        "settings": [
            {
                "label": s.label,
                "overrides": s.overrides,
                "baseline": s.baseline,
                "reference": s.reference,
                "point": list(s.point),
            }
            for s in settings
        ],
        "units": units,
        "summary": planning.summarise(units, budgets),
    }
    _write(options, experiment.name, result, PLOTS[experiment.form])
    return result


def run_learning_experiment(experiment: learning.LearningExperiment, options: Options) -> dict:
    """Every demo-planning and training unit of ``experiment``, then the result files."""
    started = provenance(options.argv, options.torch_device)
    tasks = [load_task(name) for name in options.tasks]
    names = list(options.values or experiment.settings)
    unknown = [n for n in names if n not in learning.TRAIN_SETTINGS]
    if unknown:
        raise SystemExit(f"--values: unknown learning settings {unknown} (known: {', '.join(learning.TRAIN_SETTINGS)})")
    settings = [learning.TRAIN_SETTINGS[n] for n in names]
    learning.run_units(tasks, settings, options)
    records = [learning.run_record(t, s, seed, options) for t in tasks for s in settings for seed in options.seeds]
    result = {
        "experiment": experiment.name,
        "title": experiment.title,
        "paper": experiment.paper,
        "notes": learning.__doc__,
        **started,
        **finished(),
        "tasks": list(options.tasks),
        "seeds": list(options.seeds),
        "settings": [
            {"name": s.name, "label": s.label, "keys": s.keys, "demos": s.demos, "colour": s.colour} for s in settings
        ],
        "runs": records,
        "summary": learning.summarise(records),
    }
    _write(options, experiment.name, result, figures.learning_curves)
    return result


def _write(options: Options, name: str, result: dict, plot) -> None:
    options.out.mkdir(parents=True, exist_ok=True)
    json_path, png_path = options.result_path(name, ".json"), options.result_path(name, ".png")
    write_json(json_path, result)
    plot(result, png_path)
    say(f"wrote {json_path} and {png_path}")
