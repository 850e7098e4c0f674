"""Imitation pre-training baseline (paper Appendix B, "Pre-training").

A second policy π_IL of the actor's size is fitted to the demonstrations' actions and the critic to
their discounted returns; during training the better of π and π_IL under the critic acts
(as in Hu et al. 2023, which the paper follows).
"""

from __future__ import annotations

import torch
from tensordict import TensorDict
from torch import nn


def discounted_returns(reward: torch.Tensor, gamma: float) -> torch.Tensor:
    """v_t = Σ_k γ^k r_{t+k} within each episode: reward [n, T, 1] -> [n, T, 1]."""
    out = torch.zeros_like(reward)
    running = torch.zeros_like(reward[:, 0])
    for t in range(reward.shape[1] - 1, -1, -1):
        running = reward[:, t] + gamma * running
        out[:, t] = running
    return out


def pretrain(
    actor_il: nn.Module,
    critic: nn.Module | None,
    episodes: TensorDict,
    gamma: float,
    steps: int,
    batch_size: int = 256,
    lr: float = 1e-3,
    generator: torch.Generator | None = None,
) -> dict[str, float]:
    """Fit π_IL(s, g) to the demo actions and Q(s, a, g) to the demo returns; final mean losses.

    ``actor_il`` maps (observation, goal) -> action and ``critic`` (observation, goal, action) -> value
    (the plain modules, e.g. ``Actor`` and ``Critic`` of jacta_rl.networks); episodes [n, T]. A ``critic``
    of None fits π_IL alone (the paper's pre-training setting (1)); its loss is then reported as 0.
    """
    returns = discounted_returns(episodes["next", "reward"], gamma).reshape(-1, 1)
    flat = episodes.reshape(-1)
    obs, goal, action = flat["observation"], flat["goal"], flat["action"]
    fitted = [*actor_il.parameters(), *(critic.parameters() if critic is not None else ())]
    optim = torch.optim.Adam(fitted, lr=lr)
    losses = {"loss_imitation": 0.0, "loss_value": 0.0}
    for _ in range(steps):
        pick = torch.randint(0, obs.shape[0], (batch_size,), generator=generator, device=obs.device)
        loss_pi = (actor_il(obs[pick], goal[pick]) - action[pick].clamp(-1, 1)).square().sum(-1).mean()
        loss_q = (
            (critic(obs[pick], goal[pick], action[pick]) - returns[pick]).square().mean()
            if critic is not None
            else torch.zeros((), device=obs.device)
        )
        optim.zero_grad()
        (loss_pi + loss_q).backward()
        optim.step()
        losses = {"loss_imitation": float(loss_pi.detach()), "loss_value": float(loss_q.detach())}
    return losses


class BetterOfTwo(nn.Module):
    """Acts with whichever of π and π_IL the critic values higher, state by state."""

    def __init__(self, actor: nn.Module, actor_il: nn.Module, critic: nn.Module):
        super().__init__()
        self.actor, self.actor_il, self.critic = actor, actor_il, critic

    def forward(self, observation: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        a, a_il = self.actor(observation, goal), self.actor_il(observation, goal)
        q, q_il = self.critic(observation, goal, a), self.critic(observation, goal, a_il)
        return torch.where(q_il > q, a_il, a)
