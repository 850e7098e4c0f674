"""Device resolution shared by both simulator backends, the planner, the env and the trainer."""

from __future__ import annotations

import pytest
import torch

from jacta_warp.cli.plan import main as plan_main
from jacta_warp.simulator import resolve_device


def test_auto_and_cpu_resolve() -> None:
    assert resolve_device("cpu") == torch.device("cpu")
    assert resolve_device(None).type == ("cuda" if torch.cuda.is_available() else "cpu")
    assert resolve_device("auto") == resolve_device(None)


@pytest.mark.parametrize("device", ["tpu", "cuda:x", "meta", "mps"])
def test_unknown_devices_are_refused(device: str) -> None:
    with pytest.raises(ValueError, match="device="):
        resolve_device(device)


@pytest.mark.skipif(torch.cuda.is_available(), reason="checks the message on a machine without CUDA")
def test_cuda_without_a_gpu_is_one_line_and_leaves_no_run_folder(tmp_path, capsys) -> None:
    with pytest.raises(ValueError, match="no CUDA device"):
        resolve_device("cuda")
    out = tmp_path / "run"
    assert plan_main(["task=box_push", "device=cuda", "render=false", "quiet=true", f"out={out}"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["jacta-plan: error: device='cuda': no CUDA device is available here (use device=cpu or device=auto)"]
    assert not out.exists()
