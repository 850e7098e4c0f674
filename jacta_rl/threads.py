"""Torch intra-op threads for training: on the CPU the small MLP updates run fastest on one thread.

A DDPG update of the 4 x 256 networks on a batch of 256 is too small to split: with torch at the
machine's thread count its threads contend with the simulator's (MuJoCo's rollout pool, warp's CPU
kernels) and with each other, and on the 2-core development machine one update took 110 ms on two threads
against 37 ms on one (``benchmarks/benchmark_threads.py``, ``benchmarks/results/threads_cpu_20261218.json``;
575-850 ms against 17-19 ms in an earlier session).
``torch_threads=0`` (the default of ``jacta-train`` and the examples) therefore means one thread when
training on the CPU and torch's own setting on CUDA, where the updates do not run on CPU threads.

A stock TorchRL script that never calls ``set_torch_threads`` gets one warning (``warn_many_cpu_threads``) when it
builds a ``JactaEnv`` or ``make_ddpg_loss`` on the CPU while torch runs more than one intra-op thread; a count set
through ``set_torch_threads``, any count, is the script's choice and silences it.
"""

from __future__ import annotations

import warnings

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


_state = {"chosen": False, "warned": False}
"""Process-wide: whether ``set_torch_threads`` has set the count, and whether ``warn_many_cpu_threads`` has warned."""


def set_torch_threads(requested: int, device: torch.device | str) -> int:
    """``torch.set_num_threads`` with ``resolve_torch_threads``; returns the count now in use."""
    threads = resolve_torch_threads(requested, device)
    if threads != torch.get_num_threads():
        torch.set_num_threads(threads)
    _state["chosen"] = True
    return threads


def warn_many_cpu_threads(what: str, device: torch.device | str, stacklevel: int = 3) -> None:
    """A ``UserWarning``, once per process, that ``what`` is built on the CPU while torch runs more than one
    intra-op thread and no count was set through ``set_torch_threads``; ``stacklevel`` as ``warnings.warn``'s,
    counted from the caller (3: the line that called the caller)."""
    threads = torch.get_num_threads()
    if _state["chosen"] or _state["warned"] or torch.device(device).type != "cpu" or threads <= 1:
        return
    _state["warned"] = True
    warnings.warn(
        f"jacta_rl: torch runs {threads} intra-op threads on the CPU where {what} is built; the DDPG updates of these "
        "small networks then run several times slower than on one thread (docs/learning.md, 'Threads'). Call "
        "jacta_rl.threads.set_torch_threads(0, 'cpu') first (one thread on the CPU; a count given there is taken as "
        "chosen and not warned about). Warned once per process",
        stacklevel=stacklevel,
    )
