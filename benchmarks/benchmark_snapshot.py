"""What jacta-plan's periodic search snapshots (``checkpoint_seconds``) cost, against the search itself.

For each task a search of the planner's default layout (configs/planner.yaml, or ``--set key=value``)
is ticked for ``--search-seconds``; then its snapshot is saved as jacta-plan saves it (``Snapshots.save``:
``Search.snapshot``, to the CPU, ``Search.write`` into a run folder on the same disk as ``--scratch``)
``--repeats`` times after ``--warmup``. Reported per task: median seconds per snapshot, bytes on
disk, search seconds per tick, and the share of search time the snapshots take at the default
``checkpoint_seconds`` (median / checkpoint_seconds). A snapshot writes the whole preallocated tree
(``capacity`` nodes per tree), so its cost does not grow as the tree fills.

    python benchmarks/benchmark_snapshot.py --device cpu --tasks box_push,planar_hand
"""

from __future__ import annotations

import argparse
import datetime as dt
import shlex
import statistics
import sys
import tempfile
import time
from pathlib import Path

import torch

from jacta_warp.cli.plan import Snapshots
from jacta_warp.files import write_json
from jacta_warp.planner.config import load_planner_config, parse_overrides
from jacta_warp.planner.search import Search
from jacta_warp.provenance import device_name, versions
from jacta_warp.sim import warp_quietly
from jacta_warp.task import load_task


def folder_bytes(path: Path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())


def measure(task_name: str, overrides: dict, args: argparse.Namespace) -> dict:
    config = load_planner_config({**overrides, "device": args.device})
    search = Search(load_task(task_name), config)
    ticks_before, start = search.ticks, time.perf_counter()
    while time.perf_counter() - start < args.search_seconds:
        search.tick()
    if search.device.type == "cuda":
        torch.cuda.synchronize(search.device)
    per_tick = (time.perf_counter() - start) / (search.ticks - ticks_before)
    with tempfile.TemporaryDirectory(dir=args.scratch) as scratch:
        snapshots = Snapshots(Path(scratch), config, run_id="benchmark")
        times = []
        for i in range(args.warmup + args.repeats):
            before = snapshots.seconds
            snapshots.save(search)
            if i >= args.warmup:
                times.append(snapshots.seconds - before)
        size = folder_bytes(Path(scratch) / "search")
    median = statistics.median(times)
    return {
        "task": task_name,
        "n_trees": config.n_trees,
        "batch_per_tree": config.batch_per_tree,
        "capacity": config.capacity,
        "nodes_at_snapshot": search.tree.count.tolist(),
        "snapshot_seconds": times,
        "snapshot_seconds_median": median,
        "snapshot_bytes": size,
        "search_seconds_per_tick": per_tick,
        "checkpoint_seconds": config.checkpoint_seconds,
        "share_of_search_time": median / config.checkpoint_seconds if config.checkpoint_seconds > 0 else None,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--tasks", default="box_push,planar_hand")
    parser.add_argument("--set", action="append", default=[], help="planner key=value (default: planner.yaml)")
    parser.add_argument("--search-seconds", type=float, default=10.0, help="ticking before the snapshots, s")
    parser.add_argument("--warmup", type=int, default=1)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--scratch", type=Path, default=Path("runs"), help="snapshots go to a temporary folder here")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    args = parser.parse_args()
    warp_quietly()
    args.scratch.mkdir(parents=True, exist_ok=True)
    overrides = parse_overrides(args.set)
    results = [measure(name, overrides, args) for name in args.tasks.split(",")]
    for r in results:
        print(
            f"{r['task']}: snapshot {r['snapshot_seconds_median']:.3f} s, {r['snapshot_bytes'] / 1e6:.1f} MB, "
            f"{r['share_of_search_time']:.2%} of search time at checkpoint_seconds={r['checkpoint_seconds']:g}"
        )
    device = torch.device(args.device)
    stamp = dt.datetime.now(dt.UTC)
    report = {
        "device": str(device),
        "device_name": device_name(device),
        "date": stamp.isoformat(timespec="seconds"),
        "command": shlex.join([sys.executable, *sys.argv]),
        "versions": versions(),
        "results": results,
    }
    args.out.mkdir(parents=True, exist_ok=True)
    write_json(args.out / f"snapshot_{device.type}_{stamp:%Y%m%d}.json", report)


if __name__ == "__main__":
    main()
