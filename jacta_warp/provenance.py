"""What a measurement records about where it ran: library versions and the device's name."""

from __future__ import annotations

import os
import platform

import torch


def versions() -> dict[str, str]:
    """Versions of Python and of the libraries a measurement depends on."""
    import mujoco
    import mujoco_warp
    import tensordict
    import torchrl
    import warp

    return {
        "python": platform.python_version(),
        "torch": torch.__version__,
        "warp": warp.config.version,
        "mujoco": mujoco.__version__,
        "mujoco_warp": mujoco_warp.__version__,
        "tensordict": tensordict.__version__,
        "torchrl": torchrl.__version__,
    }


def device_name(device: torch.device) -> str:
    """The GPU's name, or the CPU's with its core count (``"x86_64 (2 cores)"``)."""
    if device.type == "cuda":
        return torch.cuda.get_device_name(device)
    return f"{platform.processor() or platform.machine()} ({os.cpu_count()} cores)"
