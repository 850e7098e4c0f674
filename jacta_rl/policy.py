"""Restore a trained policy from a ``jacta-train`` run folder for deployment.

``load_policy(run_dir)`` reads ``checkpoint.pt`` (written by ``Trainer.save``) and returns the
actor π(s, s_g) -> a in [-1, 1]^nu with its input normaliser, in eval mode on the CPU, plus the
task metadata that maps it onto a robot (``jacta_rl.train.task_metadata``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import torch

from jacta_rl.networks import Actor
from jacta_rl.train import CHECKPOINT_VERSION, read_checkpoint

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
    def nu(self) -> int:
        return len(self.metadata["robot_joints"])

    @torch.no_grad()
    def __call__(self, observation: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        """Action in [-1, 1]: [..., nq + nv] x [..., nq + nv] -> [..., nu]."""
        return self.actor(observation.to(torch.float32), goal.to(torch.float32))


def load_policy(run_dir: str | Path) -> Policy:
    """The actor of ``run_dir/checkpoint.pt`` (or of the checkpoint file itself), on the CPU, eval mode.

    Raises ``ValueError`` naming the file and what is wrong when it is missing, unreadable, of
    another format or version, lacks task metadata, or its weights do not fit the task's sizes.
    """
    path = Path(run_dir)
    if path.is_dir():
        path = path / "checkpoint.pt"
    if not path.is_file():
        raise ValueError(f"no checkpoint at {path} (expected a jacta-train run folder or its checkpoint.pt)")
    state = read_checkpoint(path)  # tensors and plain data only: a crafted pickle runs no code
    if not isinstance(state, dict) or state.get("version") != CHECKPOINT_VERSION:
        found = state.get("version") if isinstance(state, dict) else type(state).__name__
        raise ValueError(f"{path} is not a jacta-train checkpoint of version {CHECKPOINT_VERSION} (found {found!r})")
    metadata = state.get("task")
    missing = [k for k in _METADATA_KEYS if not isinstance(metadata, dict) or k not in metadata]
    if missing:
        raise ValueError(f"{path} lacks task metadata {missing}")
    if "actor" not in state:
        raise ValueError(f"{path} has no actor weights")
    nu, state_dim = len(metadata["robot_joints"]), int(metadata["nq"]) + int(metadata["nv"])
    actor = Actor(state_dim, nu)
    weights = {k.removeprefix("module."): v for k, v in state["actor"].items()}
    try:
        actor.load_state_dict(weights)
    except RuntimeError as err:
        raise ValueError(f"{path}: actor weights do not fit nq + nv = {state_dim}, nu = {nu}: {err}") from err
    return Policy(actor.eval(), dict(metadata), path)
