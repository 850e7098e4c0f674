"""Planner configuration: ``configs/planner.yaml`` validated into ``PlannerConfig``, with CLI overrides."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import yaml

from jacta_warp.config import ConfigError, parse, read_yaml_mapping

CONFIGS_DIR = Path(__file__).resolve().parents[2] / "configs"


@dataclass(frozen=True, kw_only=True)
class PlannerConfig:
    """Search parameters; defaults follow the paper's Table 2 unless noted."""

    n_trees: int = 4
    """Independent trees searched in parallel (own seed stream; same task goal)."""
    batch_per_tree: int = 32
    """Extension chains running at once in each tree (parallel node selections)."""
    capacity: int = 20000
    """Preallocated nodes per tree; the search stops when a tree is full."""
    max_nodes: int = 20000
    """Node budget per tree."""
    max_seconds: float = 600.0
    """Wall-time budget, s (compilation excluded)."""
    progress_threshold: float = 0.99
    """Stop once every tree's search progress reaches this."""
    goal_bias: float = 1.0
    """b_g: chance that a goal switch picks the task goal. Table 2 uses 0 to collect many solutions."""
    n_goals: int = 30
    """n_g: goals sampled per search; after the last one the task goal is kept."""
    iterations_per_goal: int = 30
    """n_i: chains started in a tree before its goal is resampled."""
    beta_min: float = 0.2
    beta_max: float = 1.2
    extension_horizon_max: float = 10.0
    """n_e,max."""
    k_max: int = 3
    """Largest action step scale: k ~ U{1..k_max}."""
    reachability_min: float = 1e-3
    """m_min."""
    reachability_regularization: float = 1e-3
    """μ in (B_o B_oᵀ + μ I)⁻¹ (not given in the paper)."""
    goal_action_regularization: float = 1e-2
    """R = r I of the goal-directed action's one-step problem (not given in the paper)."""
    jacobian_eps: float = 1e-3
    """Finite-difference step, joint units."""
    goal_candidates: int = 16
    """Random goals drawn per switch; the first one without penetration is used."""
    max_goal_penetration: float = 1e-3
    """A sampled goal penetrating deeper than this (m) is rejected."""
    demo_mode: Literal["best", "per_goal"] = "best"
    """Demos: root -> best node per tree, or root -> closest node for each goal reached."""
    seed: int = 0
    device: str = "auto"

    def __post_init__(self) -> None:
        positive = ("n_trees", "batch_per_tree", "capacity", "max_nodes", "k_max", "n_goals", "iterations_per_goal")
        for name in positive:
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1")
        if not 0.0 <= self.goal_bias <= 1.0:
            raise ValueError("goal_bias must lie in [0, 1]")
        if not 0 < self.beta_min <= self.beta_max:
            raise ValueError("need 0 < beta_min <= beta_max")
        if self.extension_horizon_max < 1:
            raise ValueError("extension_horizon_max must be >= 1")


def parse_overrides(items: list[str]) -> dict[str, Any]:
    """``key=value`` strings -> dict; values are YAML scalars (``3``, ``0.5``, ``true``, ``cuda``)."""
    out: dict[str, Any] = {}
    for item in items:
        if "=" not in item:
            raise ConfigError("command line", item, "expected key=value")
        key, value = item.split("=", 1)
        try:
            out[key.strip()] = yaml.safe_load(value)
        except yaml.YAMLError as err:
            raise ConfigError("command line", key, f"cannot parse value {value!r}") from err
    return out


def load_planner_config(overrides: dict[str, Any] | None = None, path: Path | None = None) -> PlannerConfig:
    """Defaults from ``configs/planner.yaml`` (or ``path``), then ``overrides`` on top."""
    path = path or CONFIGS_DIR / "planner.yaml"
    data = read_yaml_mapping(path) if path.is_file() else {}
    merged = {**data, **(overrides or {})}
    source = f"{path} + command line" if overrides else str(path)
    return parse(PlannerConfig, merged, source)


def config_dict(config: PlannerConfig) -> dict[str, Any]:
    return dataclasses.asdict(config)
