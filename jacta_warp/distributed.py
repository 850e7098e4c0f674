"""Several processes of one host through ``torch.distributed``: set up by ``torchrun``, used by both CLIs.

``torchrun --nproc-per-node N`` sets ``WORLD_SIZE``, ``RANK`` and ``LOCAL_RANK``; ``process_group``
reads them and joins the group (CUDA tensors over NCCL, CPU tensors and pickled objects over gloo;
gloo alone on the CPU). Process ``r`` runs on ``cuda:LOCAL_RANK`` (or the CPU). Without those
variables, or with ``WORLD_SIZE=1``, nothing is initialised and every helper below is the identity
of a single process (rank 0 of 1), so single-process code paths stay exactly as they are.
"""

from __future__ import annotations

import datetime as dt
import os
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from typing import Any

import torch
import torch.distributed as torch_dist
from torch import nn

from jacta_warp.simulator import resolve_device

DEFAULT_TIMEOUT = dt.timedelta(minutes=30)
SEED_STRIDE = 1_000_003
"""Rank r's random streams start from seed + r * SEED_STRIDE (far from seed + 1, seed + 2 used alongside)."""


def launched_world_size() -> int:
    """Processes the launcher started (``WORLD_SIZE``; 1 without a launcher)."""
    return int(os.environ.get("WORLD_SIZE", "1"))


def launched_rank_label() -> str:
    """`` (rank r)`` for messages of a process of several, else empty."""
    return f" (rank {os.environ.get('RANK', '0')})" if launched_world_size() > 1 else ""


def active() -> bool:
    """A process group of more than one process is initialised."""
    return torch_dist.is_available() and torch_dist.is_initialized() and torch_dist.get_world_size() > 1


def rank() -> int:
    return torch_dist.get_rank() if active() else 0


def world_size() -> int:
    return torch_dist.get_world_size() if active() else 1


def is_main() -> bool:
    """Rank 0: the process that evaluates, logs and writes the run folder."""
    return rank() == 0


def local_device(requested: str) -> str:
    """The device of this process: ``requested`` itself in a single process; with several processes
    CUDA (``auto`` where CUDA is present, ``cuda``, any ``cuda:N``) becomes ``cuda:LOCAL_RANK``."""
    if launched_world_size() <= 1:
        return requested
    if resolve_device(requested).type != "cuda":
        return "cpu"
    local_rank = int(os.environ.get("LOCAL_RANK", "0"))
    if local_rank >= torch.cuda.device_count():
        raise ValueError(f"LOCAL_RANK={local_rank} but only {torch.cuda.device_count()} CUDA devices are visible")
    return f"cuda:{local_rank}"


@contextmanager
def process_group(device: str, timeout: dt.timedelta = DEFAULT_TIMEOUT) -> Iterator[str]:
    """Join the ``torchrun`` process group for the duration of the block; yields this process's device.

    A no-op with one process or when the caller has initialised the group itself. ``timeout`` bounds
    every collective, e.g. rank 0 waiting for the slowest planner shard.
    """
    local = local_device(device)
    owns = launched_world_size() > 1 and not torch_dist.is_initialized()
    if owns:
        cuda = local.startswith("cuda")
        if cuda:
            torch.cuda.set_device(torch.device(local))
        torch_dist.init_process_group("cpu:gloo,cuda:nccl" if cuda else "gloo", timeout=timeout)
    try:
        yield local
    finally:
        if owns:
            torch_dist.destroy_process_group()


def rank_seed(seed: int) -> int:
    """This rank's seed: ``seed`` itself on rank 0 (and in a single process)."""
    return seed + SEED_STRIDE * rank()


def shard_range(n: int, rank: int, world_size: int) -> range:
    """Rank ``rank``'s contiguous share of ``n`` items over ``world_size`` ranks (sizes differ by at
    most one, earlier ranks larger); the shares of all ranks cover ``range(n)`` once."""
    if n < world_size:
        raise ValueError(f"{n} items cannot be shared by {world_size} processes: need at least one each")
    base, extra = divmod(n, world_size)
    start = rank * base + min(rank, extra)
    return range(start, start + base + (rank < extra))


def shard(n: int) -> range:
    """This rank's share of ``n`` items (``range(n)`` in a single process)."""
    return shard_range(n, rank(), world_size())


def barrier() -> None:
    if active():
        torch_dist.barrier()


def gather_objects(obj: Any) -> list[Any] | None:
    """Picklable ``obj`` of every rank, in rank order, on rank 0 (``None`` elsewhere); ``[obj]`` alone.
    Tensors inside should be on the CPU."""
    if not active():
        return [obj]
    out: list[Any] | None = [None] * world_size() if is_main() else None
    torch_dist.gather_object(obj, out, dst=0)
    return out


def broadcast_object(obj: Any) -> Any:
    """Rank 0's ``obj`` on every rank."""
    if not active():
        return obj
    box = [obj]
    torch_dist.broadcast_object_list(box, src=0)
    return box[0]


def all_gather_cat(x: torch.Tensor) -> torch.Tensor:
    """Every rank's ``x`` [n, ...] (same shape on all ranks) concatenated in rank order: [world * n, ...]."""
    if not active():
        return x
    out = torch.empty((world_size() * x.shape[0], *x.shape[1:]), dtype=x.dtype, device=x.device)
    torch_dist.all_gather_into_tensor(out, x.contiguous())
    return out


def all_sum(value: int) -> int:
    """Sum of an integer over the ranks."""
    if not active():
        return value
    t = torch.tensor([value], dtype=torch.int64)
    torch_dist.all_reduce(t)
    return int(t)


def all_max(x: torch.Tensor) -> torch.Tensor:
    """Elementwise maximum of a CPU tensor (same shape on all ranks) over the ranks."""
    if not active():
        return x
    x = x.clone()
    torch_dist.all_reduce(x, op=torch_dist.ReduceOp.MAX)
    return x


def average_gradients(params: Iterable[torch.Tensor]) -> None:
    """Replace each parameter's ``.grad`` by its mean over the ranks (one flat all-reduce)."""
    if not active():
        return
    grads = [p.grad for p in params if p.grad is not None]
    if not grads:
        return
    flat = torch.cat([g.reshape(-1) for g in grads])
    torch_dist.all_reduce(flat)
    flat /= world_size()
    offset = 0
    for g in grads:
        g.copy_(flat[offset : offset + g.numel()].view_as(g))
        offset += g.numel()


@torch.no_grad()
def broadcast_modules(*modules: nn.Module | None) -> None:
    """Overwrite every parameter and buffer of ``modules`` (None skipped) in place with rank 0's values."""
    if not active():
        return
    seen: set[int] = set()
    for module in modules:
        for t in () if module is None else module.state_dict(keep_vars=True).values():
            if t.data_ptr() not in seen:
                seen.add(t.data_ptr())
                torch_dist.broadcast(t.data, src=0)
