"""Search-progress plot (like the paper's Fig. 2): progress versus nodes, one line per tree and the median."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from jacta_warp.files import save_figure


def plot_progress(history: list, path: Path, title: str = "", solution: float | None = None) -> None:
    """``history`` entries are (tick, seconds, nodes per tree, progress per tree); ``solution``: the
    progress at which a tree has a solution (1 - ε of Eq. 1), drawn as a dashed line."""
    if not history:
        return
    nodes = np.array([h[2] for h in history], dtype=float)
    progress = np.array([h[3] for h in history], dtype=float)
    fig, ax = plt.subplots(figsize=(6, 4))
    for t in range(nodes.shape[1]):
        ax.plot(nodes[:, t], progress[:, t], color="tab:blue", alpha=0.35, linewidth=1)
    ax.plot(np.median(nodes, axis=1), np.median(progress, axis=1), color="tab:blue", linewidth=2.5, label="median")
    if solution is not None:
        ax.axhline(solution, color="tab:green", linestyle="--", linewidth=1, label=f"solution ({solution:.2f})")
    ax.set_xlabel("nodes in tree")
    ax.set_ylabel("search progress")
    ax.set_ylim(min(0.0, float(progress.min())), 1.02)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    ax.set_title(title)
    fig.tight_layout()
    save_figure(fig, path)
