"""Planner configuration: ``configs/planner.yaml`` validated into ``PlannerConfig``, with CLI overrides."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import yaml

from jacta_warp.config import ConfigError, FieldError, Validated, bounded, load_yaml, parse, read_yaml_mapping
from jacta_warp.task import SEED_LIMIT

CONFIGS_DIR = Path(__file__).resolve().parents[2] / "configs"


@dataclass(frozen=True, kw_only=True)
class PlannerConfig(Validated):
    """Search parameters; defaults follow the paper's Table 2 unless noted. Every number's range is
    declared with its field and checked when the config is built."""

    n_trees: int = bounded(4, ge=1)
    """Independent trees searched in parallel (own seed stream; each its own draw of the task's start and goal
    distributions, if it has them)."""
    batch_per_tree: int = bounded(32, ge=1)
    """Extension chains running at once in each tree (parallel node selections)."""
    capacity: int = bounded(20000, ge=1)
    """Preallocated nodes per tree (>= max_nodes); fixed for the life of a search, resumes included."""
    max_nodes: int = bounded(20000, ge=1)
    """Node budget per tree."""
    max_seconds: float = bounded(600.0, gt=0)
    """Wall-time budget, s (compilation excluded)."""
    checkpoint_seconds: float = bounded(120.0, ge=0)
    """jacta-plan saves the search to its run folder after every this many seconds of search time
    (0: after every tick), and when SIGINT/SIGTERM stops it."""
    progress_threshold: float = bounded(0.99, gt=0, le=1)
    """Stop once every tree's search progress reaches this."""
    goal_bias: float = bounded(1.0, ge=0, le=1)
    """b_g: chance that a goal switch picks the task goal. Table 2 uses 0 to collect many solutions."""
    n_goals: int = bounded(30, ge=1)
    """n_g: goals sampled per search; after the last one the task goal is kept."""
    iterations_per_goal: int = bounded(30, ge=1)
    """n_i: chains started in a tree before its goal is resampled (nodes added, with goal_switch_after
    extensions)."""
    goal_switch_after: Literal["chains", "extensions"] = "chains"
    """What iterations_per_goal counts: chains started (Alg. 1's n_i iterations) or extensions, i.e. nodes
    added to the tree over all its chains (the sub-goal ratio ablation's extensions per goal)."""
    beta_min: float = bounded(0.2, gt=0)
    """β_min; β varies in [β_min, β_max] (Alg. 2). Set β_min = β_max for a fixed β (the Pareto ablation)."""
    beta_max: float = bounded(1.2, gt=0)
    """β range of the selection softmax (beta_min <= beta_max)."""
    extension_horizon_max: float = bounded(10.0, ge=1)
    """n_e,max."""
    fixed_extension_horizon: int | None = bounded(None, ge=1)
    """Every chain takes exactly this many extensions (the extension-horizon ablation); None varies n_e
    in [1, n_e,max] by Alg. 2."""
    k_max: int = bounded(3, ge=1)
    """Largest action step scale: k ~ U{1..k_max}."""
    reachability_min: float = bounded(1e-3, gt=0)
    """m_min."""
    reachability_regularization: float = bounded(1e-3, gt=0)
    """μ in (B_o B_oᵀ + μ I)⁻¹ (not given in the paper; 0 would make the solve singular out of contact)."""
    goal_action_regularization: float = bounded(1e-2, ge=0)
    """R = r I of the goal-directed action's one-step problem (not given in the paper)."""
    action_distribution: list[float] | None = bounded(None, ge=0)
    """p_a over (random, continuation, proximity, goal-directed), 4 non-negative weights, not all zero;
    None takes the task's (task.yaml planner.action_distribution). The action-type ablation sets it."""
    proximity_scale: float = bounded(1.0, ge=0)
    """Factor on the task's proximity weight Q_p (the reward-scaling ablation); 1 keeps the task's."""
    reachability_scale: float = bounded(1.0, ge=0)
    """Factor on the task's reachability weight q_m (the reward-scaling ablation); 1 keeps the task's."""
    jacobian_eps: float = bounded(1e-3, gt=0)
    """Finite-difference step, joint units."""
    goal_candidates: int = bounded(16, ge=1)
    """Random goals drawn per switch; the first one without penetration is used."""
    max_goal_penetration: float = bounded(1e-3, ge=0)
    """A sampled goal penetrating deeper than this (m) is rejected."""
    demo_mode: Literal["best", "per_goal"] = "best"
    """Demos: root -> best node per tree, or root -> closest node for each goal reached."""
    seed: int = bounded(0, ge=0, lt=SEED_LIMIT)
    """Seeds the search's random stream and the trees' start and goal draws (``Task.start_generator``,
    ``Task.goal_generator``), so the same seed gives the same trees again."""
    device: str = "auto"
    backend: Literal["warp", "mujoco", "auto"] = "auto"
    """Simulator: MuJoCo Warp, MuJoCo's threaded C rollout (CPU only), or auto (warp on CUDA, mujoco on
    the CPU, where it measured faster: jacta_warp/backends.py)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.beta_min > self.beta_max:
            raise FieldError("beta_min", f"must be <= beta_max ({self.beta_max:g}), got {self.beta_min:g}")
        if self.capacity < self.max_nodes:
            raise FieldError(
                "capacity",
                f"{self.capacity} nodes per tree cannot hold max_nodes={self.max_nodes}: set capacity >= max_nodes",
            )
        p_a = self.action_distribution
        if p_a is not None and (len(p_a) != 4 or sum(p_a) <= 0):
            raise FieldError(
                "action_distribution",
                f"must be 4 weights (random, continuation, proximity, goal-directed), not all zero, got {p_a}",
            )


PATH_KEYS = ("out", "resume")
"""The command-line keys that name a file or folder: their values are taken as typed, never read as YAML."""


def parse_overrides(items: list[str], text_keys: tuple[str, ...] = ()) -> dict[str, Any]:
    """``key=value`` strings -> dict; values are YAML scalars (``3``, ``0.5``, ``1e-4``, ``true``, ``cuda``), except
    those of ``text_keys`` (e.g. ``PATH_KEYS``): their text as typed (empty: None), so ``out=2024`` or ``out=007``
    names that folder, not the integer 2024 or 7. A key given twice takes its last value, so a script can override
    a base list of keys."""
    out: dict[str, Any] = {}
    for item in items:
        if "=" not in item:
            raise ConfigError("command line", item, "expected key=value")
        key, value = item.split("=", 1)
        key = key.strip()
        if key in text_keys:
            out[key] = value or None
            continue
        try:
            out[key] = load_yaml(value)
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
