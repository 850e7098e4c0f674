"""Learning curves of several jacta-train runs, grouped by label: one JSON and one PNG.

Each ``--run LABEL=DIR`` names a jacta-train run folder (``metrics.csv`` and ``checkpoint.pt``); a
label given several times groups seeds. The JSON keeps every run's config and per-epoch history and,
per label, the median number of online environment steps and of training seconds to the first
evaluation success rate of at least ``--success`` (``null`` where fewer than half the runs got there).

    python tools/learning_report.py --run demos=runs/train/bp_demo_s0 --run demos=runs/train/bp_demo_s1 \\
        --run ddpg=runs/train/bp_ddpg_s0 --title box_push --out benchmarks/results/learning/box_push
"""

from __future__ import annotations

import argparse
import csv
import datetime as dt
import shlex
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import torch

from jacta_warp.files import save_figure, write_json
from jacta_warp.provenance import device_name, versions


def labelled_path(item: str, what: str = "DIR") -> tuple[str, Path]:
    """``--run LABEL=PATH`` -> (label, path); ``SystemExit`` naming the form (``LABEL=<what>``) otherwise."""
    label, sep, path = item.partition("=")
    if not sep or not label or not path:
        raise SystemExit(f"--run takes LABEL={what}, got {item!r}")
    return label, Path(path)


def read_run(run_dir: Path) -> dict:
    """Config and per-epoch history of one run folder."""
    metrics, checkpoint = run_dir / "metrics.csv", run_dir / "checkpoint.pt"
    for path in (metrics, checkpoint):
        if not path.is_file():
            raise SystemExit(f"{run_dir}: no {path.name} (not a jacta-train run folder?)")
    with metrics.open() as f:
        history = [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]
    state = torch.load(checkpoint, map_location="cpu", weights_only=True)
    return {"dir": str(run_dir), "config": state["config"], "task": state["task"]["task"], "history": history}


RATE_TOLERANCE = 1e-6
"""Success rates of runs before 2026-12-18 were float32 means (9 / 10 read 0.8999999761581421): a rate within
this of the threshold reaches it."""


def reaches(rate: float, threshold: float) -> bool:
    return rate >= threshold - RATE_TOLERANCE


def steps_to_success(history: list[dict], threshold: float) -> float | None:
    """Online env steps at the first epoch whose eval success rate reaches ``threshold``."""
    return next((h["env_steps"] for h in history if reaches(h["success_rate"], threshold)), None)


def seconds_to_success(history: list[dict], threshold: float) -> float | None:
    """Training wall time (epochs including their evaluation, s) until the success rate reaches ``threshold``."""
    total = 0.0
    for h in history:
        total += h["seconds"]
        if reaches(h["success_rate"], threshold):
            return total
    return None


def median_or_none(values: list[float | None]) -> float | None:
    """Median over all runs, counting a run that never got there as infinite; None if that is the median."""
    reached = [v for v in values if v is not None]
    if not values:
        return None
    median = float(np.median(reached + [np.inf] * (len(values) - len(reached))))
    return median if np.isfinite(median) else None


def summarise(runs: list[dict], threshold: float) -> dict:
    """Per label: runs, how many reached the threshold, and the median steps to it (None below half)."""
    out = {}
    for label in dict.fromkeys(r["label"] for r in runs):
        group = [r["history"] for r in runs if r["label"] == label]
        steps = [steps_to_success(h, threshold) for h in group]
        seconds = [seconds_to_success(h, threshold) for h in group]
        out[label] = {
            "runs": len(steps),
            "reached": sum(s is not None for s in steps),
            "median_env_steps_to_success": median_or_none(steps),
            "median_seconds_to_success": median_or_none(seconds),
            "final_success_rates": [h[-1]["success_rate"] for h in group],
            # the episode from the task's own start (runs that evaluate on a start distribution log it)
            "final_success_rates_nominal": [h[-1].get("success_rate_nominal") for h in group],
            # median final d(s, s_g) / d(s_0, s_g) of the last evaluation (runs that log it)
            "final_distance_ratios": [h[-1].get("eval_distance_ratio") for h in group],
            "epochs": [len(h) for h in group],
        }
    return out


def plot(runs: list[dict], path: Path, title: str, threshold: float) -> None:
    fig, ax = plt.subplots(figsize=(7, 4.5))
    labels = list(dict.fromkeys(r["label"] for r in runs))
    colours = dict(zip(labels, plt.rcParams["axes.prop_cycle"].by_key()["color"], strict=False))
    for label in labels:
        for i, r in enumerate(x for x in runs if x["label"] == label):
            h = r["history"]
            ax.plot(
                [e["env_steps"] for e in h],
                [e["success_rate"] for e in h],
                color=colours[label],
                alpha=0.8,
                linewidth=1.2,
                marker="o",
                markersize=3,
                label=label if i == 0 else None,
            )
    ax.axhline(threshold, color="grey", linestyle=":", linewidth=1)
    ax.set_xlabel("simulated environment steps")
    ax.set_ylabel("eval success rate (noiseless, perturbed starts)")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title(title)
    fig.tight_layout()
    save_figure(fig, path)


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--run", action="append", required=True, help="LABEL=DIR of a jacta-train run")
    parser.add_argument("--success", type=float, default=0.9, help="success rate that counts as solved")
    parser.add_argument("--title", default="")
    parser.add_argument("--out", required=True, help="output path without suffix (.json and .png are written)")
    args = parser.parse_args(argv)
    runs = [{"label": label, **read_run(folder)} for label, folder in map(labelled_path, args.run)]
    out = Path(args.out)
    report = {
        "date": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
        "host": device_name(torch.device("cpu")),  # where this report ran; runs record only their device
        "run_devices": sorted({r["config"].get("device", "?") for r in runs}),
        "versions": versions(),
        "command": shlex.join(["learning_report.py", *(argv if argv is not None else sys.argv[1:])]),
        "success_threshold": args.success,
        "summary": summarise(runs, args.success),
        "runs": runs,
    }
    out.parent.mkdir(parents=True, exist_ok=True)
    write_json(out.with_suffix(".json"), report)
    plot(runs, out.with_suffix(".png"), args.title, args.success)
    for label, s in report["summary"].items():
        print(
            f"{label:<12} {s['reached']}/{s['runs']} runs reached {args.success}: "
            f"median env steps {s['median_env_steps_to_success']}, median seconds {s['median_seconds_to_success']}; "
            f"final {s['final_success_rates']}"
        )
    return report


if __name__ == "__main__":
    main()
