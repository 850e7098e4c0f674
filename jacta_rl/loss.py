"""DDPG loss of Appendix B: TorchRL's DDPGLoss with a TD(0) target clipped to the value range.

With rewards in {-1, 0} and horizon T the return lies in [-(1 - γ^T) / (1 - γ), 0]; clipping the
target there keeps value estimates from diverging (the paper's "clip the value function's objective
to the minimum value possible for the rollout horizon").
"""

from __future__ import annotations

from tensordict.nn import TensorDictModule
from torchrl.objectives import DDPGLoss
from torchrl.objectives.value import TD0Estimator


def value_bounds(gamma: float, horizon: int) -> tuple[float, float]:
    """(lowest, highest) discounted return of a horizon-T episode with rewards in {-1, 0}."""
    return -(1.0 - gamma**horizon) / (1.0 - gamma), 0.0


class ClippedTD0Estimator(TD0Estimator):
    """TD(0) target r + γ Q'(s', π'(s')) clamped to [low, high]."""

    def __init__(self, *, low: float, high: float, **kwargs):
        super().__init__(**kwargs)
        self.low, self.high = low, high

    def value_estimate(self, tensordict, *args, **kwargs):
        return super().value_estimate(tensordict, *args, **kwargs).clamp(self.low, self.high)


def make_ddpg_loss(actor: TensorDictModule, critic: TensorDictModule, gamma: float, horizon: int) -> DDPGLoss:
    """DDPGLoss with target networks and the clipped TD(0) target."""
    loss = DDPGLoss(actor, critic, delay_actor=True, delay_value=True)
    low, high = value_bounds(gamma, horizon)
    estimator = ClippedTD0Estimator(low=low, high=high, gamma=gamma, value_network=loss.actor_critic)
    estimator.set_keys(
        value=loss.tensor_keys.state_action_value,
        reward=loss.tensor_keys.reward,
        done=loss.tensor_keys.done,
        terminated=loss.tensor_keys.terminated,
    )
    loss._value_estimator = estimator  # DDPGLoss exposes no setter for a custom estimator instance
    return loss
