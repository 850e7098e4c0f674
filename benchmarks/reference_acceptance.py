"""Planner acceptance on the paper's four planar tasks, beside the public reference's figures (issue 19).

Per task, two CPU searches of ``--trees`` trees (default 5, one per seed; each tree draws its own start
and goal from the task's start and goal distributions) with ``jacta-plan`` (``python -m
jacta_warp.cli.plan``, backend default): at the reference's search settings for these tasks
(``reference``: ``batch_per_tree=1``, one extension chain per tree as the reference grows its one tree,
and ``goal_bias=0.0``, every chain aimed at one of 30 sub-goals of 30 iterations each drawn from the
goal box, as its task files set ``goal_bias: 0.0``, ``num_sub_goals: 30``, ``steps_per_goal: 30``) and
at the defaults of ``configs/planner.yaml``. A tree is solved when its progress reaches 0.95 within the
node budget; its nodes to solution are the tree's nodes then. Writes ``reference_acceptance_cpu_<date>``
(or ``--stem``) ``.json`` and ``.md`` under ``--out``::

    OMP_NUM_THREADS=1 flock /tmp/jacta-bench.lock python -m benchmarks.reference_acceptance
    python -m benchmarks.reference_acceptance --tasks box_push --runs runs/acceptance_ref
    python -m benchmarks.reference_acceptance --tasks box_push,planar_hand --trees 15 --stem acceptance_15trees
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import shlex
import statistics
import subprocess
import sys
from pathlib import Path

import torch

from benchmarks.paper.store import finished, provenance
from jacta_warp.files import read_json, write_json

REFERENCE = {
    # the public reference planner (bdaiinstitute/jacta-manipulation) on its own task files on this CPU, 10
    # seeds (issue 19): median main nodes to progress 0.95 and solved seeds
    "box_push": {"nodes": 99, "solved": 7, "seeds": 10},
    "box_push_2d": {"nodes": 1679, "solved": 6, "seeds": 10},
    "planar_hand": {"nodes": 518, "solved": 10, "seeds": 10},
    "floating_hand": {"nodes": 1425, "solved": 8, "seeds": 10},
}
NODES = {"box_push": 1000, "box_push_2d": 6000, "planar_hand": 3000, "floating_hand": 6000}
"""Node budget per tree: several times the reference's median, bounded so the set fits ~40 min of CPU."""
SETTINGS = {"reference": ["batch_per_tree=1", "goal_bias=0.0"], "defaults": []}
"""jacta-plan keys per setting: the reference's search settings (module docstring) and our defaults."""
TREES = 5


def run_one(
    task: str, label: str, extra: list[str], nodes: int, runs: Path, seed: int, reuse: bool, trees: int = TREES
) -> dict:
    """One jacta-plan search (or, with ``reuse``, the finished run of the same command in its folder): its
    per-tree solve nodes and seconds, or the error of a run that failed."""
    out = runs / f"{task}_{label.replace('=', '')}"
    command = [
        sys.executable,
        "-m",
        "jacta_warp.cli.plan",
        f"task={task}",
        "device=cpu",
        f"n_trees={trees}",
        f"max_nodes={nodes}",
        f"capacity={nodes}",
        "progress_threshold=0.95",
        "max_seconds=1200",
        f"seed={seed}",
        "quiet=true",
        "render=false",
        "overwrite=true",
        f"out={out}",
        *extra,
    ]
    shown = " ".join(["python", *command[1:]])
    done = out / "summary.json"
    same = done.is_file() and read_json(done)["command"] == shlex.join(["jacta-plan", *command[3:]])
    if not (reuse and same):
        finished_run = subprocess.run(command, check=False)
        if finished_run.returncode != 0:
            return {"command": shown, "budget_nodes": nodes, "error": f"exit code {finished_run.returncode}"}
    summary = read_json(done)
    solutions = summary["time_to_solution"]
    solved = [s["nodes"] for s in solutions if s is not None]
    return {
        "command": shown,
        "budget_nodes": nodes,
        "trees": len(solutions),
        "solved": len(solved),
        "nodes_to_solution": [s["nodes"] if s else None for s in solutions],
        "seconds_to_solution": [s["seconds"] if s else None for s in solutions],
        "median_nodes_solved": statistics.median(solved) if solved else None,
        "nodes": summary["nodes"],
        "progress": summary["progress"],
        "search_seconds": summary["search_seconds"],
        "node_expansions_per_s": summary["node_expansions_per_s"],
        "stop_reason": summary["stop_reason"],
    }


def verdict(row: dict, reference: dict) -> str:
    """Issue 19's bar at the reference's settings: median nodes within 1.5x of its, solve rate at least its."""
    if "error" in row:
        return row["error"]
    if row["median_nodes_solved"] is None:
        return "no tree solved"
    ratio = row["median_nodes_solved"] / reference["nodes"]
    rate_ok = row["solved"] / row["trees"] >= reference["solved"] / reference["seeds"]
    return f"{ratio:.2f}x nodes, {'rate ok' if rate_ok else 'rate below'}"


def markdown(result: dict) -> str:
    lines = [
        f"# Planner acceptance on the paper's planar tasks ({result['date'][:10]}, {result['device_name']})",
        "",
        f"`{result['command']}`; {result['trees']} trees per search (each its own start and goal from the task's "
        "start and goal distributions), "
        "solved = progress 0.95 within the budget; nodes = the tree's nodes when it was reached. Reference: the "
        "public reference planner on its own task files, 10 seeds (issue 19). Load average "
        f"{result['load_average_at_start']:.1f} at start, {result['load_average_at_end']:.1f} at end.",
        "",
        "| task | reference: median nodes, solved | ours, reference settings: median nodes, solved | vs reference "
        "| defaults: median nodes, solved | budget / tree |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for task, rows in result["tasks"].items():
        ref = REFERENCE[task]
        cells = [f"{ref['nodes']}, {ref['solved']}/{ref['seeds']}"]
        for label in SETTINGS:
            row = rows.get(label)
            if row is None:
                cells.extend(["not run", "-"] if label == "reference" else ["not run"])
                continue
            if "error" in row:
                cells.append(f"failed ({row['error']})")
            else:
                median = row["median_nodes_solved"]
                cells.append(f"{median if median is not None else '-'}, {row['solved']}/{row['trees']}")
            if label == "reference":
                cells.append(verdict(row, ref))
        lines.append(f"| {task} | " + " | ".join(cells) + f" | {NODES[task]} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", default=",".join(REFERENCE))
    parser.add_argument("--settings", default=",".join(SETTINGS))
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--trees", type=int, default=TREES, help="trees per search (each one seed of the reference)")
    parser.add_argument("--stem", default=None, help="output file stem (default reference_acceptance_cpu_<date>)")
    parser.add_argument("--runs", type=Path, default=Path("runs/acceptance_reference"))
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    parser.add_argument("--reuse", action="store_true", help="take finished runs of the same command from --runs")
    args = parser.parse_args(argv)
    result = provenance([], torch.device("cpu"))
    result["command"] = " ".join(["python -m benchmarks.reference_acceptance", *(argv or sys.argv[1:])])
    result["reference"] = REFERENCE
    result["trees"] = args.trees
    unknown = set(args.settings.split(",")) - set(SETTINGS)
    if unknown:
        parser.error(f"unknown settings {sorted(unknown)}: choose from {', '.join(SETTINGS)}")
    result["tasks"] = {}
    for task in args.tasks.split(","):
        result["tasks"][task] = {
            label: run_one(task, label, SETTINGS[label], NODES[task], args.runs, args.seed, args.reuse, args.trees)
            for label in args.settings.split(",")
        }
    result.update(finished())
    stem = args.stem or f"reference_acceptance_cpu_{dt.datetime.now(dt.UTC):%Y%m%d}"
    args.out.mkdir(parents=True, exist_ok=True)
    write_json(args.out / f"{stem}.json", result)
    (args.out / f"{stem}.md").write_text(markdown(result))
    print(f"wrote {args.out / stem}.json (OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS')})")


if __name__ == "__main__":
    main()
