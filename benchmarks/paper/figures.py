"""The experiments' figures in the paper's forms: progress curves, bars per setting, a heat map, learning curves.

Every function takes an experiment's result dict (as written to its JSON) and a PNG path; one panel per task.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import EngFormatter

from jacta_warp.files import save_figure

BLUE, BLACK = "tab:blue", "black"


def _title(fig, result: dict, panels: int) -> None:
    n = len(result["seeds"])
    text = f"{result['experiment']}: {result['title']} ({result['device_name']}, {n} seed{'' if n == 1 else 's'})"
    fig.suptitle(textwrap.fill(text, width=max(40, 48 * panels)), fontsize=9)


def _panels(n: int, rows: int = 1, width: float = 4.2, height: float = 3.4):
    fig, axes = plt.subplots(rows, n, figsize=(width * n, height * rows), squeeze=False)
    return fig, axes


def step_curve(nodes: list[int], progress: list[float], grid: np.ndarray) -> np.ndarray:
    """progress(n) on ``grid`` from a unit's improvement trace: 0 before its first point, held after its last."""
    index = np.searchsorted(np.asarray(nodes), grid, side="right") - 1
    values = np.asarray(progress, dtype=float)[np.clip(index, 0, None)]
    return np.where(index >= 0, values, 0.0)


def progress_curves(result: dict, path: Path) -> None:
    """Fig. 2's form: best-node search progress versus nodes, every seed thin, the median over seeds bold."""
    tasks = result["tasks"]
    fig, axes = _panels(len(tasks))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, task in zip(axes[0], tasks, strict=True):
        budget = result["budgets"][task]
        grid = np.arange(1, budget + 1)
        for i, setting in enumerate(result["settings"]):
            units = [u for u in result["units"] if u["task"] == task and u["setting"] == setting["label"]]
            curves = np.array(
                [step_curve(u["record"]["trace"]["nodes"], u["record"]["trace"]["progress"], grid) for u in units]
            )
            colour = BLUE if len(result["settings"]) == 1 else colours[i % len(colours)]
            for curve in curves:
                ax.plot(grid, curve, color=colour, alpha=0.3, linewidth=0.8)
            label = (
                (f"median of {len(units)} seeds" if len(units) > 1 else "1 seed")
                if len(result["settings"]) == 1
                else setting["label"]
            )
            ax.plot(grid, np.median(curves, axis=0), color=colour, linewidth=2.2, label=label)
        solution = units[0]["record"]["solution_progress"] if units else None
        if solution is not None:
            ax.axhline(
                solution, color="tab:green", linestyle="--", linewidth=1, label=f"solution (1 - ε = {solution:.2f})"
            )
        ax.set_title(task)
        ax.set_xlabel("nodes in the tree")
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("search progress (best node)")
    axes[0][-1].legend(loc="lower right", fontsize=8)
    _title(fig, result, len(tasks))
    fig.tight_layout()
    save_figure(fig, path)


def setting_bars(result: dict, path: Path) -> None:
    """The ablations' form: mean progress over the search per setting (bar: mean over seeds, line: ±1 std,
    dots: seeds); fixed settings blue, the planner's own choice black."""
    tasks = result["tasks"]
    fig, axes = _panels(len(tasks), width=max(4.2, 0.55 * len(result["settings"]) + 1.5))
    for ax, task in zip(axes[0], tasks, strict=True):
        summary = result["summary"].get(task, {})
        labels = [s["label"] for s in result["settings"]]
        for x, setting in enumerate(result["settings"]):
            entry = summary.get(setting["label"])
            if entry is None:
                continue
            colour = BLACK if setting["baseline"] else "grey" if setting["reference"] else BLUE
            ax.bar(x, entry["mean"], color=colour, alpha=0.75, width=0.7)
            ax.errorbar(x, entry["mean"], yerr=entry["std"], color="grey", capsize=3)
            ax.scatter(
                [x] * len(entry["mean_progress"]),
                entry["mean_progress"],
                color="white",
                edgecolor=colour,
                s=14,
                zorder=3,
            )
        ax.set_xticks(range(len(labels)), labels, rotation=45, ha="right", fontsize=8)
        ax.set_title(task)
        ax.set_ylim(0, 1.02)
        ax.set_xlabel(result.get("x_label", ""))
        ax.grid(alpha=0.3, axis="y")
    axes[0][0].set_ylabel("average progress over the search")
    _title(fig, result, len(tasks))
    fig.tight_layout()
    save_figure(fig, path)


def reward_heatmap(result: dict, path: Path) -> None:
    """The reward ablation's form: mean progress over the search and seeds per (proximity, reachability)
    scale; viridis, so purple is bad and yellow is good as in the paper."""
    tasks = result["tasks"]
    points = [tuple(s["point"]) for s in result["settings"]]
    p_scales = sorted({p for p, _ in points})
    m_scales = sorted({m for _, m in points})
    fig, axes = _panels(len(tasks), width=4.6, height=4.0)
    for ax, task in zip(axes[0], tasks, strict=True):
        grid = np.full((len(p_scales), len(m_scales)), np.nan)
        for setting in result["settings"]:
            entry = result["summary"].get(task, {}).get(setting["label"])
            if entry is not None:
                p, m = setting["point"]
                grid[p_scales.index(p), m_scales.index(m)] = entry["mean"]
        image = ax.imshow(grid, cmap="viridis", vmin=0.0, vmax=1.0, origin="lower")
        for (i, j), value in np.ndenumerate(grid):
            if np.isfinite(value):
                ax.text(
                    j,
                    i,
                    f"{value:.2f}",
                    ha="center",
                    va="center",
                    fontsize=7,
                    color="white" if value < 0.6 else "black",
                )
        ax.set_xticks(range(len(m_scales)), [f"{m:g}" for m in m_scales])
        ax.set_yticks(range(len(p_scales)), [f"{p:g}" for p in p_scales])
        ax.set_xlabel("reachability scale (× task q_m)")
        if ax is axes[0][0]:  # one label for the row: the next panel's would overlap this one's ticks
            ax.set_ylabel("proximity scale (× task Q_p)")
        ax.set_title(task)
    fig.colorbar(image, ax=axes[0].tolist(), shrink=0.8, label="average progress over the search")
    _title(fig, result, len(tasks))
    save_figure(fig, path)


def learning_curves(result: dict, path: Path) -> None:
    """Fig. 3's form: evaluation success rate and d/d0 versus the total actions taken (planner actions
    included), every seed thin, the median over seeds bold (a finished run holds its last value)."""
    tasks = result["tasks"]
    fig, axes = _panels(len(tasks), rows=2, width=4.4, height=3.2)
    for col, task in enumerate(tasks):
        for setting in result["settings"]:
            runs = [r for r in result["runs"] if r["task"] == task and r["setting"] == setting["name"]]
            if not runs:
                continue
            runs = [r for r in runs if r["actions"]]
            if not runs:
                continue
            grid = np.linspace(min(r["actions"][0] for r in runs), max(r["actions"][-1] for r in runs), 200)
            for row, key in enumerate(("success_rate", "eval_distance_ratio")):
                ax = axes[row][col]
                curves = []
                for r in runs:
                    x, y = np.asarray(r["actions"], float), np.asarray(r[key], float)
                    ax.plot(x, y, color=setting["colour"], alpha=0.35, linewidth=0.8, marker="o", markersize=2.5)
                    index = np.searchsorted(x, grid, side="right") - 1
                    curves.append(np.where(index >= 0, y[np.clip(index, 0, None)], np.nan))
                label = f"{setting['label']} ({len(runs)})" if row == 0 else None
                ax.plot(grid, np.nanmedian(np.array(curves), axis=0), color=setting["colour"], linewidth=2, label=label)
        axes[0][col].set_title(task)
        axes[0][col].set_ylim(-0.02, 1.02)
        axes[1][col].set_ylim(bottom=0)
        axes[1][col].set_xlabel("total actions taken (planner actions included)")
        for row in range(2):
            axes[row][col].grid(alpha=0.3)
            axes[row][col].xaxis.set_major_formatter(EngFormatter(sep=""))  # 20k, not 20000 run into its neighbours
    axes[0][0].set_ylabel("eval success rate")
    axes[1][0].set_ylabel("eval d(s, s_g) / d(s_0, s_g)")
    axes[0][-1].legend(fontsize=8, loc="lower right")
    _title(fig, result, len(tasks))
    fig.tight_layout()
    save_figure(fig, path)
