"""The options every experiment takes (parsed in ``benchmarks.paper.__main__``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch

from jacta_warp.sim import resolve_device

DEFAULT_TASKS = ("box_push", "box_push_2d", "planar_hand", "floating_hand")
"""The planar tasks, the CPU share of the paper's tasks (the robot tasks run with the GPU session)."""


@dataclass(frozen=True, kw_only=True)
class Options:
    argv: list[str]
    """The command line as given (recorded in the results)."""
    tasks: tuple[str, ...] = DEFAULT_TASKS
    seeds: tuple[int, ...] = (0, 1, 2, 3, 4)
    device: str = "cpu"
    nodes: int | dict[str, int] | None = None
    """Node budget per tree: one for every task, per task, or None for each experiment's default."""
    batch_per_tree: int | None = None
    """Chains per tree of planner units; None: the experiment's default."""
    values: tuple[str, ...] | None = None
    """The values an experiment varies (horizons, β, goal counts, action combinations, scales, settings)."""
    planner: dict[str, Any] = field(default_factory=dict)
    """Extra PlannerConfig keys for every planner unit."""
    plan: dict[str, Any] = field(default_factory=dict)
    """Extra jacta-plan keys for every demo-planning unit."""
    train: dict[str, Any] = field(default_factory=dict)
    """Extra jacta-train keys for every training unit."""
    epochs: int | None = None
    """jacta-train epochs; None: the task's (the paper's Table 4)."""
    imitation_steps: int = 2000
    jobs: int = 1
    """Units run at once, each in its own process (warp runs a search on one core)."""
    runs: Path = Path("runs/paper")
    out: Path = Path("benchmarks/results/paper")
    tag: str | None = None
    quiet: bool = False

    @property
    def torch_device(self) -> torch.device:
        return resolve_device(self.device)

    def result_path(self, name: str, suffix: str) -> Path:
        """``<out>/<name>_<tag><suffix>``; the tag defaults to the device type (cpu, cuda)."""
        return self.out / f"{name}_{self.tag or self.torch_device.type}{suffix}"
