"""What a jacta-train checkpoint must hold before it is continued or deployed.

``Trainer.load`` and ``load_policy`` read the file with ``weights_only=True`` and then check, before they change
anything: counters a run reaches (whole numbers >= 0) and a history of one row per epoch that agrees with them;
weights, optimiser moments and replay-buffer transitions of the sizes of the networks and task that read them;
random states the generators take. Each problem is a ``ValueError`` of one line naming the file and the part
(``Search.load`` holds a saved search to the same standard).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from pathlib import Path

import torch

from jacta_warp.config import ConfigError, parse_value

COUNTERS = ("epoch", "env_steps", "demo_steps", "eval_env_steps")
"""The trainer's counters; a history row records each at the end of its epoch."""
REQUIRED_COUNTERS = ("epoch", "env_steps")
"""Every checkpoint version has these; the others default to 0 (older checkpoints)."""
COLLECTOR_COUNTERS = ("cycle", "epoch", "online_frames", "demo_frames", "batches", "traj")
"""Counters of ``MixingCollector.state_dict`` (and, but ``cycle`` and ``epoch``, of ``PlannerCollector``'s)."""
SUCCESS_KEYS = ("success_rate", "success_rate_nominal")
"""History entries that are fractions of episodes, in [0, 1]."""


def check_counts(data: Mapping, keys: Iterable[str], source: str, required: Iterable[str] = ()) -> None:
    """Every ``keys`` entry of ``data`` present (``required`` ones must be) is a whole number >= 0."""
    for key in keys:
        if key not in data:
            if key in required:
                raise ConfigError(source, key, "missing")
            continue
        value = parse_value(int, data[key], source, key)
        if value < 0:
            raise ConfigError(source, key, f"must be >= 0, got {value}")


def _real(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def check_history(state: Mapping, path: Path) -> None:
    """The checkpoint's counters (``COUNTERS``) and ``history``: one row per epoch, ``epoch`` 1, 2, ... in order,
    every entry a finite number, success rates in [0, 1], counters that never decrease and that end at the
    checkpoint's own."""
    check_counts(state, COUNTERS, str(path), REQUIRED_COUNTERS)
    history, epoch = state.get("history"), state["epoch"]
    if not isinstance(history, list) or len(history) != epoch:
        rows = f"{len(history)} rows" if isinstance(history, list) else repr(history)[:40]
        raise ValueError(f"{path}: history holds {rows} for epoch {epoch} (one row per epoch trained): not as saved")
    previous: dict = {}
    for i, row in enumerate(history):
        source = f"{path}: history[{i}]"
        if not isinstance(row, dict) or row.get("epoch") != i + 1:
            found = row.get("epoch") if isinstance(row, dict) else row
            raise ValueError(f"{source}: epoch {str(found)[:40]}, expected {i + 1}: not as saved")
        bad = next((key for key, value in row.items() if not _real(value)), None)
        if bad is not None:
            raise ValueError(f"{source}: {bad} {str(row[bad])[:40]} is not a finite number")
        check_counts(row, COUNTERS, source)
        rate = next((key for key in SUCCESS_KEYS if key in row and not 0 <= row[key] <= 1), None)
        if rate is not None:
            raise ValueError(f"{source}: {rate} {row[rate]} is not a fraction in [0, 1]")
        fell = next((key for key in COUNTERS if row.get(key, math.inf) < previous.get(key, 0)), None)
        if fell is not None:
            raise ValueError(f"{source}: {fell} {row[fell]} is below the previous epoch's {previous[fell]}")
        previous = row
    other = next((key for key in COUNTERS if key in previous and key in state and previous[key] != state[key]), None)
    if other is not None:
        raise ValueError(f"{path}: {other} {state[other]}, but its last epoch's row says {previous[other]}")


def check_imitation_only(value: object, path: Path) -> None:
    """``imitation_only``: None, or π_IL's evaluation, a mapping of finite numbers."""
    if value is None:
        return
    if not isinstance(value, dict) or not all(_real(v) for v in value.values()):
        raise ValueError(f"{path}: imitation_only {str(value)[:60]} is not an evaluation (finite numbers)")


def weights_mismatch(module: torch.nn.Module, weights: object) -> str | None:
    """How state dict ``weights`` does not fit ``module``: the first entry missing, unknown to it or of another
    size; None when it fits."""
    if not isinstance(weights, Mapping) or not all(isinstance(v, torch.Tensor) for v in weights.values()):
        return "they are not a state dict of tensors"
    expected = module.state_dict()
    missing = next((key for key in expected if key not in weights), None)
    if missing is not None:
        return f"{missing} is missing"
    unknown = next((key for key in weights if key not in expected), None)
    if unknown is not None:
        return f"{unknown} is no entry of the network"
    for key, value in expected.items():
        if weights[key].shape != value.shape:
            return f"{key} is {list(weights[key].shape)} in the file, {list(value.shape)} in the network"
    return None


def check_weights(module: torch.nn.Module, weights: object, path: Path, name: str, sizes: str) -> None:
    """``weights_mismatch`` as a ``ValueError``: ``<path>: <name> weights do not fit <sizes>: <what differs>``."""
    mismatch = weights_mismatch(module, weights)
    if mismatch is not None:
        raise ValueError(f"{path}: {name} weights do not fit {sizes}: {mismatch}")


def check_optimizer(optimizer: torch.optim.Optimizer, saved: object, path: Path, name: str) -> None:
    """``saved`` (an ``Optimizer.state_dict``) fits ``optimizer``: as many parameters per group, moments of each
    parameter's size and step counts >= 0."""
    groups = saved.get("param_groups") if isinstance(saved, dict) else None
    moments = saved.get("state") if isinstance(saved, dict) else None
    if not isinstance(groups, list) or not isinstance(moments, dict) or not all(isinstance(g, dict) for g in groups):
        raise ValueError(f"{path}: {name} is not an optimiser state")
    sizes, ours = [len(g.get("params", ())) for g in groups], [len(g["params"]) for g in optimizer.param_groups]
    if sizes != ours:
        raise ValueError(f"{path}: {name} holds {sizes} parameters per group, the networks {ours}")
    params = {
        index: param
        for group, own in zip(groups, optimizer.param_groups, strict=True)
        for index, param in zip(group["params"], own["params"], strict=True)
    }
    for index, entry in moments.items():
        param = params.get(index)
        if param is None or not isinstance(entry, dict):
            raise ValueError(f"{path}: {name} holds a state for parameter {index!r}, which no group lists")
        for key, value in entry.items():
            value = value.item() if key == "step" and isinstance(value, torch.Tensor) and value.numel() == 1 else value
            if key == "step" and not (_real(value) and value >= 0):
                raise ValueError(f"{path}: {name} step {value} of parameter {index} is not a count of steps")
            if isinstance(value, torch.Tensor) and value.shape != param.shape:
                shapes = f"{list(value.shape)}, the parameter {list(param.shape)}"
                raise ValueError(f"{path}: {name} {key} of parameter {index} is {shapes}")


def check_random_states(saved: object, generators: Mapping[str, torch.Generator], path: Path) -> None:
    """Each saved state of ``generators`` (name -> the generator it restores) is one that generator's kind takes
    (tried on a new generator of its device, so nothing is changed)."""
    if not isinstance(saved, dict):
        raise ValueError(f"{path}: random is not a set of generator states")
    for name, generator in generators.items():
        if name not in saved:
            raise ValueError(f"{path}: random: {name} is missing")
        try:
            torch.Generator(generator.device).set_state(saved[name].cpu())
        except (AttributeError, RuntimeError, TypeError) as err:
            raise ValueError(
                f"{path}: random: {name} is not a state of a {generator.device} generator ({err})"
            ) from err


def check_buffer(saved: object, layout: Mapping[str, tuple[int, ...]], path: Path) -> None:
    """The replay buffer's ``size``, writer counters and transitions: each a tensor of ``size`` rows, and those of
    ``layout`` (flat key -> shape of one transition) of that shape."""
    source = f"{path}: replay_buffer"
    if not isinstance(saved, dict) or not isinstance(saved.get("transitions"), dict):
        raise ValueError(f"{source} is not a replay buffer's state")
    check_counts(saved, ("size",), source, required=("size",))
    check_counts(
        saved.get("writer") if isinstance(saved.get("writer"), dict) else {}, ("_cursor", "_write_count"), source
    )
    size, transitions = saved["size"], saved["transitions"]
    for key, value in transitions.items():
        if not isinstance(value, torch.Tensor) or value.shape[:1] != (size,):
            shape = list(value.shape) if isinstance(value, torch.Tensor) else type(value).__name__
            raise ValueError(f"{source}: {key} is {shape}, not {size} transitions")
    for key, shape in layout.items():
        if size and key in transitions and tuple(transitions[key].shape[1:]) != tuple(shape):
            raise ValueError(
                f"{source}: {key} is {list(transitions[key].shape)}, the task's transitions are {[size, *shape]}"
            )
