"""DDPG loss of Appendix B: TorchRL's DDPGLoss with a TD(0) target clipped to the value range.

With rewards in {-1, 0} and horizon T the return lies in [-(1 - γ^T) / (1 - γ), 0]; clipping the
target there keeps value estimates from diverging (the paper's "clip the value function's objective
to the minimum value possible for the rollout horizon").

The target networks normalise their inputs with the live statistics (``sync_target_normalizer``), as
the HER implementation shares one normaliser between main and target networks: Polyak-averaged
statistics lag the data, so the target critic would read next states in other coordinates.

The actor loss carries the quadratic action penalty of the HER implementation the paper follows
(Andrychowicz et al. 2017, ``action_l2 = 1``): -Q(s, π(s), g) + λ mean(π(s)²). Without it a flat
critic (every state at the clipped floor, as before the first successes) drives the tanh outputs
into saturation, and the policy then pushes at full command regardless of the goal.

Target networks: TorchRL's ``SoftUpdate(loss, tau=0.05)``, stepped ONCE PER CYCLE after the cycle's
updates (Alg. 3; ``jacta-train``'s ``tau``), not after every update with TorchRL's usual τ = 0.005:
stepped per update the box_push_friction critic collapsed to the clipped floor (docs/learning.md). With
``terminated_key="absorbing"`` and ``jacta_rl.transforms.AbsorbingSuccess`` in the buffer no value is
bootstrapped past a success.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase, unravel_key
from tensordict.nn import TensorDictModule
from torchrl.objectives import DDPGLoss
from torchrl.objectives.value import TD0Estimator

from jacta_rl.transforms import ABSORBING_KEY


def value_bounds(gamma: float, horizon: int) -> tuple[float, float]:
    """(lowest, highest) discounted return of a horizon-T episode with rewards in {-1, 0}."""
    return -(1.0 - gamma**horizon) / (1.0 - gamma), 0.0


class ClippedTD0Estimator(TD0Estimator):
    """TD(0) target r + γ Q'(s', π'(s')) clamped to [low, high]. A batch without the terminated key is refused:
    TorchRL's TD(0) then reads ``("next", "done")`` in its place, which stops bootstrapping at the horizon's
    truncation too and, for ``"absorbing"``, never at a success, silently."""

    def __init__(self, *, low: float, high: float, **kwargs):
        super().__init__(**kwargs)
        self.low, self.high = low, high

    def value_estimate(self, tensordict, *args, **kwargs):
        key = unravel_key(("next", self.tensor_keys.terminated))
        if key not in tensordict.keys(include_nested=True):
            hint = (
                ": it is written on extend by the replay buffer's transform jacta_rl.transforms.replay_transform "
                "(or AbsorbingSuccess)"
                if key == ("next", ABSORBING_KEY)
                else ""
            )
            raise KeyError(
                f"the DDPG batch has no {key}, the key that stops bootstrapping (make_ddpg_loss's terminated_key; "
                f"without it TorchRL's TD(0) would stop at every ('next', 'done'), truncation included){hint}"
            )
        return super().value_estimate(tensordict, *args, **kwargs).clamp(self.low, self.high)


class PenalisedDDPGLoss(DDPGLoss):
    """DDPGLoss whose actor loss adds ``action_l2`` x mean squared action of the current policy."""

    def __init__(self, *args, action_l2: float = 0.0, **kwargs):
        super().__init__(*args, **kwargs)
        self.action_l2 = action_l2

    def loss_actor(self, tensordict: TensorDictBase):
        loss, metadata = super().loss_actor(tensordict)
        if self.action_l2 > 0:
            inputs = tensordict.select(*self.actor_in_keys).detach()
            with self.actor_network_params.to_module(self.actor_network):
                action = self.actor_network(inputs).get(self.actor_network.out_keys[0])
            loss = loss + self.action_l2 * action.pow(2).mean()
        return loss, metadata


@torch.no_grad()
def sync_target_normalizer(loss: DDPGLoss) -> None:
    """Copy the live normaliser statistics into the target networks' parameters (call before updates)."""
    pairs = (
        (loss.actor_network_params, loss.target_actor_network_params),
        (loss.value_network_params, loss.target_value_network_params),
    )
    for live, target in pairs:
        for key, value in target.items(include_nested=True, leaves_only=True):
            if "normalizer" in key:
                value.copy_(live.get(key))


def make_ddpg_loss(
    actor: TensorDictModule,
    critic: TensorDictModule,
    gamma: float,
    horizon: int,
    action_l2: float = 1.0,
    terminated_key: str | None = None,
) -> DDPGLoss:
    """DDPGLoss with target networks, the clipped TD(0) target and the action penalty ``action_l2``;
    ``terminated_key`` (e.g. ``"absorbing"``) replaces the ``terminated`` key that stops bootstrapping."""
    loss = PenalisedDDPGLoss(actor, critic, delay_actor=True, delay_value=True, action_l2=action_l2)
    low, high = value_bounds(gamma, horizon)
    estimator = ClippedTD0Estimator(low=low, high=high, gamma=gamma, value_network=loss.actor_critic)
    estimator.set_keys(
        value=loss.tensor_keys.state_action_value,
        reward=loss.tensor_keys.reward,
        done=loss.tensor_keys.done,
        terminated=loss.tensor_keys.terminated,
    )
    loss._value_estimator = estimator  # DDPGLoss exposes no setter for a custom estimator instance
    if terminated_key is not None:
        loss.set_keys(terminated=terminated_key)
    return loss
