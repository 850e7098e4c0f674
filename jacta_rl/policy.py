"""Restore a trained policy from a ``jacta-train`` run folder for deployment.

``load_policy(run_dir)`` reads ``checkpoint.pt`` (written by ``Trainer.save``) and returns the
actor π(s, s_g) -> a in [-1, 1]^nu with its input normaliser, in eval mode on the CPU, plus the
task metadata that maps it onto a robot (``jacta_rl.train.task_metadata``). ``Policy`` is a plain
``(observation, goal)`` callable; for TorchRL (``env.rollout``, collectors) take ``Policy.module``:

    policy = load_policy("runs/train/box_push_friction_...")
    env = JactaEnv(policy.metadata["task"], num_envs=10)
    with torch.no_grad():
        rollout = env.rollout(env.task.horizon, policy.module)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import torch
from tensordict.nn import TensorDictModule

from jacta_rl.checkpoint_checks import check_weights
from jacta_rl.networks import Actor
from jacta_rl.train import (
    CHECKPOINT_VERSION,
    READABLE_VERSIONS,
    checkpoint_activation,
    first_non_finite,
    read_checkpoint,
)

_METADATA_KEYS = (
    "task",
    "robot_joints",
    "object_joints",
    "actuators",
    "action_magnitude",
    "ctrl_lower",
    "ctrl_upper",
    "action_time_step",
    "physics_timestep",
    "nq",
    "nv",
)


@dataclass(frozen=True)
class Policy:
    """A restored actor and what deployment needs to know about its task."""

    actor: Actor
    metadata: dict
    """``task_metadata`` of the training task: task, robot_joints, actuators, action_magnitude, ..."""
    path: Path
    """The checkpoint file it came from."""

    @property
    def module(self) -> TensorDictModule:
        """The actor as a TorchRL policy, ``observation``, ``goal`` -> ``action``. The ``Policy`` itself cannot be one:
        ``env.rollout`` wraps a plain callable with every observation key as an argument, and a collector refuses
        it."""
        return TensorDictModule(self.actor, in_keys=["observation", "goal"], out_keys=["action"])

    @property
    def nu(self) -> int:
        return len(self.metadata["robot_joints"])

    @torch.no_grad()
    def __call__(self, observation: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        """Action in [-1, 1]: [..., nq + nv] x [..., nq + nv] -> [..., nu]."""
        return self.actor(observation.to(torch.float32), goal.to(torch.float32))


def _metadata_problem(metadata: dict) -> str | None:
    """What is of the wrong type or size in ``task_metadata`` (a crafted or foreign checkpoint), else None."""

    def real(v) -> bool:
        return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)

    if not isinstance(metadata["task"], str) or not metadata["task"]:
        return f"task {metadata['task']!r} is not a task name"
    for key in ("robot_joints", "object_joints", "actuators"):
        if not isinstance(metadata[key], list) or not all(isinstance(n, str) for n in metadata[key]):
            return f"{key} {metadata[key]!r} is not a list of names"
    for key in ("nq", "nv"):
        if isinstance(metadata[key], bool) or not isinstance(metadata[key], int) or metadata[key] < 0:
            return f"{key} {metadata[key]!r} is not a whole number >= 0"
    nu = len(metadata["robot_joints"])
    for key in ("action_magnitude", "ctrl_lower", "ctrl_upper"):
        value = metadata[key]
        if not isinstance(value, list) or len(value) != nu or not all(real(v) for v in value):
            return f"{key} {value!r} is not {nu} finite numbers (one per robot joint)"
    for key in ("action_time_step", "physics_timestep"):
        if not real(metadata[key]) or metadata[key] <= 0:
            return f"{key} {metadata[key]!r} is not a positive number of seconds"
    return None


def load_policy(run_dir: str | Path) -> Policy:
    """The actor of ``run_dir/checkpoint.pt`` (or of the checkpoint file itself), on the CPU, eval mode.

    Raises ``ValueError`` naming the file and what is wrong when it is missing, unreadable, of
    another format or version, lacks task metadata or has metadata of the wrong type or size, or its weights
    are not finite or do not fit the task's sizes.
    """
    path = Path(run_dir)
    if path.is_dir():
        path = path / "checkpoint.pt"
    if not path.is_file():
        raise ValueError(f"no checkpoint at {path} (expected a jacta-train run folder or its checkpoint.pt)")
    state = read_checkpoint(path)  # tensors and plain data only: a crafted pickle runs no code
    if not isinstance(state, dict) or state.get("version") not in READABLE_VERSIONS:
        found = state.get("version") if isinstance(state, dict) else type(state).__name__
        raise ValueError(f"{path} is not a jacta-train checkpoint of version {CHECKPOINT_VERSION} (found {found!r})")
    activation = checkpoint_activation(state, path)
    metadata = state.get("task")
    missing = [k for k in _METADATA_KEYS if not isinstance(metadata, dict) or k not in metadata]
    if missing:
        raise ValueError(f"{path} lacks task metadata {missing}")
    wrong = _metadata_problem(metadata)
    if wrong:
        raise ValueError(f"{path}: task metadata {wrong}")
    if "actor" not in state:
        raise ValueError(f"{path} has no actor weights")
    weights = state["actor"]
    if not isinstance(weights, dict) or not all(isinstance(v, torch.Tensor) for v in weights.values()):
        raise ValueError(f"{path}: the actor weights are not a state dict of tensors")
    bad = first_non_finite({"actor": weights})
    if bad is not None:  # training never saves these; deployed, the watchdog would stop at the first action
        raise ValueError(f"{path}: non-finite {bad}")
    nu, state_dim = len(metadata["robot_joints"]), metadata["nq"] + metadata["nv"]
    actor = Actor(state_dim, nu, activation=activation)
    weights = {str(k).removeprefix("module."): v for k, v in weights.items()}
    check_weights(actor, weights, path, "actor", f"nq + nv = {state_dim}, nu = {nu}")
    actor.load_state_dict(weights)
    return Policy(actor.eval(), dict(metadata), path)
