"""Whole-command wall time of ``jacta-plan`` on one tree: this checkout against a baseline, back to back (issue 30).

The reference comparison of issue 30 times a user's whole command: interpreter start and imports, setup, the
search to progress 0.95, and writing the run folder. This script runs the same ``jacta-plan`` command (our
defaults with ``n_trees=1``, ``progress_threshold=0.95``, ``render=false``) from each source tree in turn,
seed by seed and alternating which tree goes first, so both see the same load, and records per run the
process wall seconds, the summary's setup and search seconds, the time to import ``jacta_warp.cli.plan``
alone (a fresh interpreter; the part of the wall time before any work) and the nodes to solution. Runs of
the same seed grow the same tree in both checkouts unless a change alters the search, which the JSON shows
(``nodes`` per seed)::

    git archive HEAD | tar -x -C /tmp/base   # the baseline: a plain copy of the last commit
    python -m benchmarks.plan_wall_time --baseline-tree /tmp/base --seeds 1,2,3,4,5

Writes ``benchmarks/results/plan_wall_time_cpu_<date>.json`` (or ``--out``).
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import torch

from benchmarks.paper.store import finished, provenance
from jacta_warp.files import read_json, write_json

ROOT = Path(__file__).resolve().parents[1]
KEYS = ["device=cpu", "n_trees=1", "progress_threshold=0.95", "render=false", "quiet=true", "overwrite=true"]
"""jacta-plan keys of every run besides task, seed and out: the defaults with one tree, stopped at 0.95."""
IMPORT = "import time; t = time.perf_counter(); import jacta_warp.cli.plan; print(time.perf_counter() - t)"


def environment(tree: Path) -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(tree), "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS", "1")}


def import_seconds(tree: Path) -> float:
    """Seconds to import ``jacta_warp.cli.plan`` from ``tree`` in a fresh interpreter."""
    out = subprocess.run(
        [sys.executable, "-c", IMPORT], cwd=tree, env=environment(tree), capture_output=True, text=True, check=True
    )
    return float(out.stdout.strip().splitlines()[-1])


def run_plan(tree: Path, task: str, seed: int, out: Path, extra: list[str]) -> dict:
    """One ``python -m jacta_warp.cli.plan`` from ``tree``: wall seconds and the summary's figures."""
    command = [sys.executable, "-m", "jacta_warp.cli.plan", f"task={task}", f"seed={seed}", f"out={out}", *KEYS, *extra]
    start = time.perf_counter()
    subprocess.run(command, cwd=tree, env=environment(tree), check=True, capture_output=True)
    wall = time.perf_counter() - start
    summary = read_json(out / "summary.json")
    solution = summary["time_to_solution"][0]
    return {
        "wall_seconds": wall,
        "setup_seconds": summary["setup_seconds"],
        "search_seconds": summary["search_seconds"],
        "ticks": summary["ticks"],
        "nodes": summary["nodes"][0],
        "solution": solution,
        "progress": summary["progress"][0],
    }


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline-tree", type=Path, required=True, help="checkout to compare against")
    parser.add_argument("--task", default="planar_hand")
    parser.add_argument("--seeds", default="1,2,3,4,5")
    parser.add_argument("--extra", default="", help="more jacta-plan keys, space-separated")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    trees = {"this": ROOT, "baseline": args.baseline_tree.resolve()}
    result = provenance([], torch.device("cpu"))
    result["command"] = " ".join(["python -m benchmarks.plan_wall_time", *argv])
    result["jacta_plan_keys"] = KEYS + args.extra.split()
    result["trees"] = {name: str(path) for name, path in trees.items()}
    runs: dict[str, list[dict]] = {name: [] for name in trees}
    imports: dict[str, list[float]] = {name: [] for name in trees}
    with tempfile.TemporaryDirectory() as scratch:
        for i, seed in enumerate(int(s) for s in args.seeds.split(",")):
            order = list(trees) if i % 2 == 0 else list(reversed(trees))
            for name in order:
                imports[name].append(import_seconds(trees[name]))
                row = run_plan(trees[name], args.task, seed, Path(scratch) / name, args.extra.split())
                runs[name].append({"seed": seed, **row})
                print(f"seed {seed} {name}: wall {row['wall_seconds']:.1f} s, search {row['search_seconds']:.1f} s")
    result["runs"] = runs
    result["import_seconds"] = imports
    result["median"] = {
        name: {
            key: statistics.median(r[key] for r in rows)
            for key in ("wall_seconds", "setup_seconds", "search_seconds", "nodes")
        }
        | {"import_seconds": statistics.median(imports[name])}
        for name, rows in runs.items()
    }
    wall = [a["wall_seconds"] / b["wall_seconds"] for a, b in zip(runs["this"], runs["baseline"], strict=True)]
    result["wall_ratio_this_over_baseline"] = {"per_seed": wall, "median": statistics.median(wall)}
    result["same_search"] = [a["nodes"] == b["nodes"] for a, b in zip(runs["this"], runs["baseline"], strict=True)]
    result.update(finished())
    out = args.out or ROOT / "benchmarks/results" / f"plan_wall_time_cpu_{dt.datetime.now(dt.UTC):%Y%m%d}.json"
    write_json(out, result)
    print(f"median wall ratio this/baseline {result['wall_ratio_this_over_baseline']['median']:.2f}; {out}")


if __name__ == "__main__":
    main()
