"""GaussianEpsilonNoise: the paper's exploration (Table 3), as TorchRL's AdditiveGaussianModule + EGreedyModule."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import Bounded
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import AdditiveGaussianModule, EGreedyModule

from jacta_rl.exploration import GaussianEpsilonNoise

N = 200_000


def noised(module, action: torch.Tensor) -> torch.Tensor:
    with set_exploration_type(ExplorationType.RANDOM):
        return module(TensorDict({"action": action.clone()}, batch_size=action.shape[:1]))["action"]


def test_noise_and_random_actions_are_torchrls_in_distribution() -> None:
    torch.manual_seed(0)
    base = torch.full((N, 2), 0.5)
    ours = noised(GaussianEpsilonNoise(0.2, 0.3), base)
    spec = Bounded(-1.0, 1.0, shape=(N, 2))
    theirs = noised(
        torch.nn.Sequential(AdditiveGaussianModule(spec, sigma_init=0.2, sigma_end=0.2), EGreedyModule(spec, 0.3, 0.3)),
        base,
    )
    assert ours.abs().max() <= 1.0
    for q in (0.05, 0.25, 0.5, 0.75, 0.95):  # the same mixture of clipped Gaussian and uniform, per dimension
        assert torch.quantile(ours[:, 0], q) == pytest.approx(float(torch.quantile(theirs[:, 0], q)), abs=0.01)
    exact = torch.full((N, 2), 0.5)
    with_eps_only = noised(GaussianEpsilonNoise(0.0, 0.3), exact)
    random_rows = (with_eps_only != 0.5).any(1)
    assert random_rows.float().mean() == pytest.approx(0.3, abs=0.01), "one draw per world, not per dimension"
    assert ((with_eps_only != 0.5).all(1) == random_rows).all(), "a random world gets a whole random action"


def test_no_noise_unless_exploring() -> None:
    action = torch.full((8, 3), 0.25)
    module = GaussianEpsilonNoise(0.5, 1.0)
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        out = module(TensorDict({"action": action.clone()}, batch_size=[8]))["action"]
    assert torch.equal(out, action)
    with pytest.raises(ValueError, match="epsilon in \\[0, 1\\]"):
        GaussianEpsilonNoise(0.1, 1.5)
