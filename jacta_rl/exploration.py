"""The exploring policy's noise (paper Table 3): Gaussian action noise, then a random action with probability η.

``GaussianEpsilonNoise`` computes what TorchRL's ``AdditiveGaussianModule`` followed by ``EGreedyModule`` computes
for a ``Bounded(-1, 1)`` action spec: a + σ N(0, 1) clipped to [-1, 1], replaced with probability η (per world) by
a uniform draw from [-1, 1], only under ``ExplorationType.RANDOM`` (or none set). It draws from torch's generator
on the action's device, as they do, with three draws per call and none of their spec checks, which cost a fifth of
a CPU env step of two worlds (0.3-0.4 ms of about 2 ms).
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.envs.utils import ExplorationType, exploration_type


class GaussianEpsilonNoise(TensorDictModuleBase):
    """Noise on ``action`` [*batch, n] in [-1, 1]: ``sigma`` (std, action units) and ``epsilon`` (probability)."""

    def __init__(self, sigma: float, epsilon: float, action_key: str = "action"):
        super().__init__()
        if not (sigma >= 0 and 0 <= epsilon <= 1):
            raise ValueError(f"sigma must be >= 0 and epsilon in [0, 1], got sigma={sigma}, epsilon={epsilon}")
        self.sigma, self.epsilon = float(sigma), float(epsilon)
        self.in_keys = [action_key]
        self.out_keys = [action_key]

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        if exploration_type() not in (ExplorationType.RANDOM, None):
            return tensordict
        key = self.in_keys[0]
        action = tensordict.get(key)
        noisy = (action + self.sigma * torch.randn_like(action)).clamp(-1.0, 1.0)
        random = torch.rand(action.shape[:-1], device=action.device)[..., None] < self.epsilon
        uniform = torch.rand_like(action) * 2.0 - 1.0
        tensordict.set(key, torch.where(random, uniform, noisy))
        return tensordict
