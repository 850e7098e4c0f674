"""Torch intra-op threads for training: on the CPU the small MLP updates run fastest on one thread.

A DDPG update of the 4 x 256 networks on a batch of 256 is too small to split: with torch at the
machine's thread count its threads contend with the simulator's (MuJoCo's rollout pool, warp's CPU
kernels) and with each other, and on the 2-core development machine one update took 110 ms on two threads
against 37 ms on one (``benchmarks/benchmark_threads.py``, ``benchmarks/results/threads_cpu_20261218.json``;
575-850 ms against 17-19 ms in an earlier session).
``torch_threads=0`` (the default of ``jacta-train`` and the examples) therefore means one thread when
training on the CPU and torch's own setting on CUDA, where the updates do not run on CPU threads.
"""

from __future__ import annotations

import torch

AUTO = 0
"""``torch_threads`` value that picks the thread count from the device."""


def resolve_torch_threads(requested: int, device: torch.device | str) -> int:
    """Threads for ``requested`` (>= 1 as given; ``AUTO``: 1 on the CPU, torch's current count on CUDA)."""
    if requested < 0:
        raise ValueError(f"torch_threads must be >= 0 (0: automatic), got {requested}")
    if requested != AUTO:
        return requested
    return 1 if torch.device(device).type == "cpu" else torch.get_num_threads()


def set_torch_threads(requested: int, device: torch.device | str) -> int:
    """``torch.set_num_threads`` with ``resolve_torch_threads``; returns the count now in use."""
    threads = resolve_torch_threads(requested, device)
    if threads != torch.get_num_threads():
        torch.set_num_threads(threads)
    return threads
