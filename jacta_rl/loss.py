"""DDPG loss of Appendix B: TorchRL's DDPGLoss with a TD(0) target clipped to the value range.

With rewards in {-1, 0} and horizon T the return lies in [-(1 - γ^T) / (1 - γ), 0]; clipping the
target there keeps value estimates from diverging (the paper's "clip the value function's objective
to the minimum value possible for the rollout horizon"). ``loss.make_value_estimator(gamma=...)``, as
TorchRL scripts call it, rebuilds the clipped target with the new γ; another estimator type is refused.

The target networks normalise their inputs with the live statistics (``sync_target_normalizer``), as
the HER implementation shares one normaliser between main and target networks: Polyak-averaged
statistics lag the data, so the target critic would read next states in other coordinates.

The actor loss carries the quadratic action penalty of the HER implementation the paper follows
(Andrychowicz et al. 2017, ``action_l2 = 1``): -Q(s, π(s), g) + λ mean(π(s)²), on the actor output the critic
reads (a stock ``TensorDictSequential(MLP -> "param", TanhModule -> "action")``: ``"action"``). Without it a flat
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
from tensordict import NestedKey, TensorDictBase, unravel_key
from tensordict.nn import TensorDictModule
from torchrl.objectives import DDPGLoss
from torchrl.objectives.utils import ValueEstimators, default_value_kwargs
from torchrl.objectives.value import TD0Estimator

from jacta_rl.threads import warn_many_cpu_threads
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
    """DDPGLoss whose actor loss adds ``action_l2`` x mean squared action of the current policy.

    The penalised action is the actor output the critic reads (``action_key``): for a stock
    ``TensorDictSequential(MLP -> "param", TanhModule -> "action")`` that is ``"action"``, not the pre-tanh
    ``"param"``. With ``horizon`` (``make_ddpg_loss`` passes it) the value estimator is the clipped TD(0) of
    ``value_bounds(gamma, horizon)``, also when rebuilt by ``make_value_estimator(gamma=...)`` (the TorchRL
    habit); another estimator type is refused, as it would drop the clipping."""

    def __init__(self, *args, action_l2: float = 0.0, horizon: int | None = None, **kwargs):
        super().__init__(*args, **kwargs)
        self.action_l2 = action_l2
        self.horizon = horizon
        self.action_key = _critic_action_key(self.actor_network.out_keys, self.value_network.in_keys)

    def loss_actor(self, tensordict: TensorDictBase):
        loss, metadata = super().loss_actor(tensordict)
        if self.action_l2 > 0:
            inputs = tensordict.select(*self.actor_in_keys).detach()
            with self.actor_network_params.to_module(self.actor_network):
                action = self.actor_network(inputs).get(self.action_key)
            loss = loss + self.action_l2 * action.pow(2).mean()
        return loss, metadata

    def make_value_estimator(self, value_type=None, **hyperparams):
        """The clipped TD(0) target (``ClippedTD0Estimator``) with ``gamma`` (default: the current one) and
        TorchRL's other TD(0) keyword arguments; the bounds follow the new gamma. Without ``horizon``:
        TorchRL's ``DDPGLoss.make_value_estimator``."""
        horizon = getattr(self, "horizon", None)  # None also while DDPGLoss.__init__ runs
        if horizon is None:
            return super().make_value_estimator(value_type, **hyperparams)
        if value_type not in (None, ValueEstimators.TD0):
            raise ValueError(
                f"make_ddpg_loss's loss keeps its TD(0) target clipped to the horizon's return range; "
                f"{value_type!r} would drop the clipping: call make_value_estimator(gamma=...) without a type, or "
                "build torchrl.objectives.DDPGLoss yourself for another estimator"
            )
        current = self._value_estimator
        gamma = hyperparams.pop("gamma", None)
        if gamma is None:
            gamma = float(current.gamma) if current is not None else default_value_kwargs(ValueEstimators.TD0)["gamma"]
        low, high = value_bounds(float(gamma), horizon)
        estimator = ClippedTD0Estimator(low=low, high=high, gamma=gamma, value_network=self.actor_critic, **hyperparams)
        estimator.set_keys(
            value=self.tensor_keys.state_action_value,
            reward=self.tensor_keys.reward,
            done=self.tensor_keys.done,
            terminated=self.tensor_keys.terminated,
        )
        self._value_estimator = estimator  # DDPGLoss exposes no setter for a custom estimator instance
        return self


def _critic_action_key(actor_out_keys, critic_in_keys) -> NestedKey:
    """The one actor output the critic reads (the action DDPG differentiates); a ValueError naming both key lists
    when there is none or several."""
    read = [key for key in map(unravel_key, actor_out_keys) if key in set(map(unravel_key, critic_in_keys))]
    if len(read) != 1:
        raise ValueError(
            f"the critic must read exactly one of the actor's outputs, the action (actor out_keys "
            f"{list(actor_out_keys)}, critic in_keys {list(critic_in_keys)}; {len(read)} shared): give the critic "
            "the key the actor writes its action to"
        )
    return read[0]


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
    parameter = next(actor.parameters(), None)
    warn_many_cpu_threads("a DDPG loss", parameter.device if parameter is not None else "cpu")
    loss = PenalisedDDPGLoss(actor, critic, delay_actor=True, delay_value=True, action_l2=action_l2, horizon=horizon)
    loss.make_value_estimator(gamma=gamma)
    if terminated_key is not None:
        loss.set_keys(terminated=terminated_key)
    return loss
