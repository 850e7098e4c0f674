"""Shared fixtures: tasks and simulators are built once per session (kernel compilation is the slow part)."""

from __future__ import annotations

import functools

import pytest
import torch
import warp as wp

from jacta_warp.sim import BatchedSim
from jacta_warp.task import Task, load_task

wp.config.quiet = True

PLANAR_TASKS = ["box_push", "box_push_2d", "planar_hand", "floating_hand"]


@functools.cache
def cached_task(name: str) -> Task:
    return load_task(name)


@functools.cache
def cached_sim(name: str, nworld: int, device: str = "cpu") -> BatchedSim:
    return BatchedSim(cached_task(name), nworld, device)


DEVICES = ["cpu", pytest.param("cuda", marks=pytest.mark.gpu)]
"""Parametrisation for tests that must hold on both devices: the GPU computes what the CPU computes."""


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if torch.cuda.is_available():
        return
    skip = pytest.mark.skip(reason="needs a CUDA device")
    for item in items:
        if "gpu" in item.keywords:
            item.add_marker(skip)


@pytest.fixture(autouse=True)
def _seed() -> None:
    torch.manual_seed(0)
