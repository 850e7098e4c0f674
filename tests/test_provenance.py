"""jacta_warp.provenance: what every result file records about where it ran."""

import os

import torch

from jacta_warp.provenance import device_name, versions


def test_versions_name_every_library_a_measurement_depends_on() -> None:
    found = versions()
    assert set(found) == {"python", "torch", "warp", "mujoco", "mujoco_warp", "tensordict", "torchrl"}
    assert found["torch"] == torch.__version__


def test_a_cpu_is_named_with_its_core_count() -> None:
    assert device_name(torch.device("cpu")).endswith(f"({os.cpu_count()} cores)")
