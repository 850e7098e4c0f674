"""What torch's intra-op thread count costs jacta-train on the CPU: one DDPG update and one cycle's collection.

Each setting runs in a fresh process (without OMP_NUM_THREADS / MKL_NUM_THREADS, as a user's shell has
them) that builds a ``Trainer`` with ``torch_threads=<setting>`` (``auto`` = 0, the default), fills the
replay buffer with ``--warmup`` cycles, then times ``--repeats`` collections of one cycle's episodes and
``--repeats`` calls of ``Trainer.update`` (``--updates`` DDPG updates each, batch 256). Reported per
setting: medians, and the epoch time they imply at the default 50 cycles x 40 updates
(50 x (collect + 40 x update); evaluation not included). ``default_over_fastest`` is the ratio of the
default's implied epoch time to the fastest setting's, from the same run.

    flock /tmp/jacta-bench.lock python benchmarks/benchmark_threads.py --out benchmarks/results/threads_cpu_<date>.json
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CYCLES, UPDATES = 50, 40
"""jacta-train's default cycles per epoch and updates per cycle (configs/train.yaml)."""


def child(args: argparse.Namespace) -> dict:
    """One setting, in this process: medians of collection and update times, seconds."""
    import torch

    from jacta_rl.train import TrainConfig, Trainer

    threads = 0 if args.threads == "auto" else int(args.threads)
    config = TrainConfig(device="cpu", updates=args.updates, torch_threads=threads, eval_episodes=1, seed=0)
    with tempfile.TemporaryDirectory() as out:
        trainer = Trainer(args.task, config, Path(out))
        collect, update = [], []
        for i in range(args.warmup + args.repeats):
            start = time.perf_counter()
            episodes = trainer.collect(0.0).reshape(-1)
            elapsed = time.perf_counter() - start
            trainer.normalizer.update(torch.cat((episodes["observation"], episodes["goal"]), -1))
            trainer.buffer.extend(episodes)
            if i >= args.warmup:
                collect.append(elapsed)
        for i in range(1 + args.repeats):  # the first call warms the autograd paths
            start = time.perf_counter()
            trainer.update()
            if i:
                update.append((time.perf_counter() - start) / args.updates)
    collect_s, update_s = statistics.median(collect), statistics.median(update)
    return {
        "torch_threads": args.threads,
        "threads_in_use": torch.get_num_threads(),
        "backend": trainer.env.sim.backend,
        "collect_s": collect,
        "update_s": update,
        "collect_s_median": collect_s,
        "update_s_median": update_s,
        "epoch_s_implied": CYCLES * (collect_s + UPDATES * update_s),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", default="box_push")
    parser.add_argument("--settings", default=None, help="comma-separated torch_threads (default: 1, ..., cores, auto)")
    parser.add_argument("--warmup", type=int, default=2, help="cycles collected before timing")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--updates", type=int, default=10, help="DDPG updates per timed Trainer.update call")
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--threads", default="auto", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(child(args)))
        return
    import torch

    from jacta_warp.provenance import device_name, versions

    cores = os.cpu_count() or 1
    settings = (
        args.settings.split(",") if args.settings else [*map(str, sorted({1, max(cores // 2, 1), cores})), "auto"]
    )
    env = {k: v for k, v in os.environ.items() if k not in ("OMP_NUM_THREADS", "MKL_NUM_THREADS")}
    load_before = Path("/proc/loadavg").read_text().split()[:3]
    results = []
    for setting in settings:
        command = [sys.executable, __file__, "--child", f"--threads={setting}", f"--task={args.task}"]
        command += [f"--warmup={args.warmup}", f"--repeats={args.repeats}", f"--updates={args.updates}"]
        done = subprocess.run(command, env=env, capture_output=True, text=True, check=True)
        results.append(json.loads(done.stdout.strip().splitlines()[-1]))
        r = results[-1]
        print(
            f"torch_threads={setting}: update {1e3 * r['update_s_median']:.1f} ms, collect "
            f"{1e3 * r['collect_s_median']:.0f} ms, implied epoch {r['epoch_s_implied']:.0f} s",
            file=sys.stderr,
        )
    fastest = min(r["epoch_s_implied"] for r in results)
    default = next((r for r in results if r["torch_threads"] == "auto"), None)
    report = {
        "benchmark": "torch intra-op threads in jacta-train (benchmarks/benchmark_threads.py)",
        "date": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
        "command": shlex.join([Path(sys.executable).name, *sys.argv]),
        "device": device_name(torch.device("cpu")),
        "versions": versions(),
        "load_average_before": load_before,
        "load_average_after": Path("/proc/loadavg").read_text().split()[:3],
        "task": args.task,
        "implied_epoch": f"{CYCLES} cycles x (collect + {UPDATES} updates), evaluation excluded",
        "results": results,
        "fastest_epoch_s_implied": fastest,
        "default_over_fastest": default["epoch_s_implied"] / fastest if default else None,
    }
    text = json.dumps(report, indent=2) + "\n"
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        tmp = args.out.with_suffix(".tmp")
        tmp.write_text(text)
        tmp.replace(args.out)
    print(text)


if __name__ == "__main__":
    main()
