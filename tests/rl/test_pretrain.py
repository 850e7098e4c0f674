"""Imitation pre-training: discounted returns, fitting the demos, and the better-of-two policy."""

from __future__ import annotations

import torch
from tensordict import TensorDict

from jacta_rl.networks import Actor, Critic
from jacta_rl.pretrain import BetterOfTwo, discounted_returns, pretrain


def test_discounted_returns_by_hand() -> None:
    reward = torch.tensor([[-1.0, -1.0, 0.0], [-1.0, 0.0, 0.0]])[..., None]
    v = discounted_returns(reward, 0.5)[..., 0]
    torch.testing.assert_close(v, torch.tensor([[-1.5, -1.0, 0.0], [-1.0, 0.0, 0.0]]))


def test_pretraining_fits_the_demonstrations() -> None:
    torch.manual_seed(0)
    n, t = 8, 10
    obs = torch.randn(n, t, 4)
    episodes = TensorDict(
        {
            "observation": obs,
            "goal": torch.zeros(n, t, 4),
            "action": torch.tanh(obs[..., :1]),  # a simple state -> action map to imitate
            "next": {"reward": -torch.ones(n, t, 1)},
        },
        [n, t],
    )
    actor = Actor(4, 1, hidden=64, depth=2)
    critic = Critic(actor.normalizer, 4, 1, hidden=64, depth=2)
    first = pretrain(actor, critic, episodes, gamma=0.9, steps=1, batch_size=64)
    last = pretrain(actor, critic, episodes, gamma=0.9, steps=300, batch_size=64)
    assert last["loss_imitation"] < 0.2 * first["loss_imitation"]
    assert last["loss_value"] < first["loss_value"]


def test_better_of_two_picks_the_higher_valued_action() -> None:
    class Constant(torch.nn.Module):
        def __init__(self, value: float):
            super().__init__()
            self.value = value

        def forward(self, observation, goal):
            return torch.full((observation.shape[0], 1), self.value)

    class PrefersPositive(torch.nn.Module):
        def forward(self, observation, goal, action):
            return action * observation[:, :1]  # positive actions are better where obs > 0

    policy = BetterOfTwo(Constant(-1.0), Constant(1.0), PrefersPositive())
    obs = torch.tensor([[1.0, 0.0], [-1.0, 0.0]])
    assert policy(obs, obs).squeeze(-1).tolist() == [1.0, -1.0]
