"""Choosing a simulator backend: ``warp`` (MuJoCo Warp, ``BatchedSim``), ``mujoco`` (MuJoCo's threaded
C rollout, ``MujocoSim``) or ``auto``.

``auto`` takes warp on CUDA and ``CPU_DEFAULT`` on the CPU: the backend measured faster there. In
``benchmarks/results/scaling_cpu_backends_20261215.json`` (``benchmarks/benchmark_scaling.py --device cpu``,
both backends in one run on a 2-core CPU shared with other jobs) mujoco ran every configuration
faster on box_push_friction, box_push_2d_friction, planar_hand_flip and floating_hand_quarter_turn (the
task names since issue 19): 2.1-8x the rollout physics steps/s (1 to 64 worlds), 1.1-6.5x the
Jacobians/s (1 to 16 nodes) and 1.7-5.8x the planner's node expansions/s (8 to 128 chains); two
earlier runs at a load average near 8 agreed (2.1-5.5x planner).

Only the warp backend imports warp and MuJoCo Warp (``jacta_warp.sim``), when ``make_sim`` first builds one.
"""

from __future__ import annotations

from typing import Literal

import torch

from jacta_warp.mujoco_sim import MujocoSim
from jacta_warp.simulator import Simulator, device_type, resolve_device
from jacta_warp.task import Task

Backend = Literal["warp", "mujoco", "auto"]
BACKENDS: tuple[str, ...] = ("warp", "mujoco", "auto")
CPU_DEFAULT: Literal["warp", "mujoco"] = "mujoco"
"""The faster backend on the CPU (see the module docstring)."""


def resolve_backend(backend: str, device: str | torch.device | None) -> Literal["warp", "mujoco"]:
    """``auto`` -> warp on CUDA, ``CPU_DEFAULT`` on the CPU; a backend that cannot run on ``device`` is an error."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    kind = device_type(device)
    if backend == "auto":
        return "warp" if kind == "cuda" else CPU_DEFAULT
    if backend == "mujoco" and kind != "cpu":
        raise ValueError(f"backend=mujoco runs on the CPU, not {device}: use backend=warp or backend=auto there")
    return backend


def make_sim(
    task: Task,
    nworld: int,
    device: str | torch.device | None = None,
    backend: str = "auto",
    *,
    max_action_steps: int = 3,
) -> Simulator:
    """A simulator of ``nworld`` worlds of ``task`` on ``device`` with the chosen ``backend``."""
    device = resolve_device(device)
    if resolve_backend(backend, device) == "warp":
        from jacta_warp.sim import BatchedSim  # warp and MuJoCo Warp load only for this backend

        return BatchedSim(task, nworld, device, max_action_steps=max_action_steps)
    return MujocoSim(task, nworld, device, max_action_steps=max_action_steps)
