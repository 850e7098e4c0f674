"""Learning curve: evaluation success rate versus environment steps."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from jacta_warp.files import save_figure


def plot_learning_curve(history: list[dict], path: Path, title: str = "") -> None:
    if not history:
        return
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot([h["env_steps"] for h in history], [h["success_rate"] for h in history], "-o", markersize=3)
    ax.set_xlabel("online environment steps")
    ax.set_ylabel("eval success rate")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.set_title(title)
    fig.tight_layout()
    save_figure(fig, path)
