"""PlannerConfig: every number has a declared range, checked when a config is parsed or built."""

from __future__ import annotations

import dataclasses
import typing

import pytest

from jacta_warp.config import ConfigError, field_bounds
from jacta_warp.planner.config import PATH_KEYS, PlannerConfig, load_planner_config, parse_overrides


def test_every_numeric_key_declares_its_range() -> None:
    hints = typing.get_type_hints(PlannerConfig)
    numeric = [f.name for f in dataclasses.fields(PlannerConfig) if hints[f.name] in (int, float)]
    assert len(numeric) >= 20
    assert [name for name in numeric if field_bounds(PlannerConfig, name) is None] == []


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"jacobian_eps": 0.0}, r"jacobian_eps: must be > 0, got 0.0"),
        ({"progress_threshold": 0.0}, r"progress_threshold: must be in \(0, 1\]"),
        ({"progress_threshold": 1.5}, r"progress_threshold: must be in \(0, 1\]"),
        ({"max_seconds": 0.0}, r"max_seconds: must be > 0"),
        ({"max_seconds": float("nan")}, r"max_seconds: expected a finite number"),
        ({"capacity": 100, "max_nodes": 200}, r"capacity: 100 nodes per tree cannot hold max_nodes=200"),
        ({"reachability_min": 0.0}, r"reachability_min: must be > 0"),
        ({"reachability_regularization": 0.0}, r"reachability_regularization: must be > 0"),
        ({"goal_candidates": 0}, r"goal_candidates: must be >= 1"),
        ({"max_goal_penetration": -1.0}, r"max_goal_penetration: must be >= 0"),
        ({"beta_min": 2.0}, r"beta_min: must be <= beta_max \(1.2\)"),
        ({"k_max": 0}, r"k_max: must be >= 1"),
        ({"seed": -1}, r"seed: must be in \[0, 9223372036854775808\), got -1"),
        ({"seed": 2**63}, r"seed: must be in \[0, 9223372036854775808\)"),  # would draw seed 0's goals
    ],
)
def test_out_of_range_values_are_refused_at_parse_time(overrides: dict, match: str) -> None:
    with pytest.raises(ConfigError, match=r"planner\.yaml \+ command line: " + match):
        load_planner_config(overrides)


def test_zero_regularisation_of_the_goal_action_is_honoured() -> None:
    assert load_planner_config({"goal_action_regularization": 0.0}).goal_action_regularization == 0.0


def test_1e_notation_on_the_command_line_is_a_number() -> None:
    assert load_planner_config(parse_overrides(["jacobian_eps=1e-4"])).jacobian_eps == 1e-4


def test_path_keys_are_taken_as_typed() -> None:
    # YAML read out=007 as the integer 7 and out=2024 as an int that Path() refused with a traceback
    keys = parse_overrides(["out=007", "resume=2024-06-01", "seed=007"], PATH_KEYS)
    assert keys == {"out": "007", "resume": "2024-06-01", "seed": 7}
    assert parse_overrides(["out="], PATH_KEYS) == {"out": None}  # empty: the default folder, as before


def test_ablation_keys_default_to_the_papers_search() -> None:
    config = load_planner_config()
    assert config.fixed_extension_horizon is None and config.action_distribution is None
    assert (config.proximity_scale, config.reachability_scale, config.goal_switch_after) == (1.0, 1.0, "chains")
    tuned = PlannerConfig(fixed_extension_horizon=4, action_distribution=[1.0, 0.0, 0.0, 1.0], proximity_scale=0.0)
    assert tuned.fixed_extension_horizon == 4 and tuned.proximity_scale == 0.0


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"fixed_extension_horizon": 0}, r"fixed_extension_horizon: must be >= 1"),
        ({"fixed_extension_horizon": 2.5}, r"fixed_extension_horizon: expected an integer"),
        ({"action_distribution": [1.0, 1.0, 1.0]}, r"action_distribution: must be 4 weights"),
        ({"action_distribution": [1.0, -1.0, 1.0, 1.0]}, r"action_distribution\[1\]: must be >= 0"),
        ({"action_distribution": [0.0, 0.0, 0.0, 0.0]}, r"action_distribution: .*not all zero"),
        ({"proximity_scale": -1.0}, r"proximity_scale: must be >= 0"),
        ({"reachability_scale": float("inf")}, r"reachability_scale: expected a finite number"),
        ({"goal_switch_after": "goals"}, r"goal_switch_after: expected one of"),
    ],
)
def test_out_of_range_ablation_keys_are_refused(overrides: dict, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        load_planner_config(overrides)
