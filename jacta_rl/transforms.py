"""The recipe's data pieces as TorchRL transforms, for a stock script's ``TensorDictReplayBuffer``.

TorchRL replay buffers call a transform's ``inv`` on ``extend`` and its ``forward`` on ``sample``. Here:

- ``SelectTransitions`` (extend): keeps ``TRANSITION_KEYS`` of every batch, so the storage holds the same keys
  whatever the source (TorchRL's ``Collector``, ``PlannerCollector``, ``load_demo_transitions``, an env with
  transforms that add keys): a ``LazyTensorStorage`` takes its keys from the first batch, and rows of a later
  batch without one of them would keep uninitialised memory there, a key the first lacked garbage in the earlier
  rows, silently. It refuses a batch without those keys, and the planner's padded demonstration layout
  (``load_demos``: ``mask``, no ``("next", "goal")``; use ``load_demo_transitions`` or ``PlannerCollector``);
- ``DropInvalid`` (extend): drops rows flagged ``("next", "invalid")`` by ``JactaEnv`` (a non-finite
  action or world: no real transition);
- ``ExecutedAction`` (extend): stores the action ``JactaEnv`` executed, clamped to [-1, 1] in float32 (the env
  leaves the policy's action in the rollout, as TorchRL envs do);
- ``AbsorbingSuccess`` (extend and sample): writes ``("next", "absorbing")`` = terminated | success (the Eq. 1
  reward 0), the key to give the loss as ``terminated`` (``loss.set_keys(terminated="absorbing")``) so that no
  value is bootstrapped past a success (``docs/learning.md``: what made box_push_friction learn);
- ``NormalizerUpdate`` (extend): adds the written observations and goals to the running statistics of
  the normaliser the actor and critic share (``jacta_rl.networks.RunningNormalizer``), so online
  episodes and demonstrations that never passed through the env are normalised alike.

``replay_transform`` composes them in that order:

    buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(1_000_000), batch_size=256,
                                    transform=replay_transform(actor.module.normalizer))
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.envs.transforms import Compose, Transform

from jacta_rl.buffers import TRANSITION_KEYS
from jacta_rl.env import ACTION_DTYPE, is_success
from jacta_rl.networks import RunningNormalizer

ABSORBING_KEY = "absorbing"
"""Per-transition flag (under "next") that stops bootstrapping: terminated, or success when absorbing."""


class SelectTransitions(Transform):
    """On ``extend``: the batch's ``TRANSITION_KEYS``, whatever else it holds; a ``ValueError`` for the planner's
    demonstration layout, a ``KeyError`` for a batch without one of those keys."""

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        return tensordict

    def _inv_call(self, tensordict: TensorDictBase) -> TensorDictBase:
        keys = set(tensordict.keys(include_nested=True, leaves_only=True))
        if "mask" in keys:
            raise ValueError(
                "replay buffer: this batch is the planner's demonstration layout (load_demos: padded past 'mask', no "
                "('next', 'goal')); extend jacta_rl.buffers.load_demo_transitions(folder) or PlannerCollector "
                "batches instead"
            )
        missing = [key for key in TRANSITION_KEYS if key not in keys]
        if missing:
            raise KeyError(f"replay buffer: the batch lacks the transition keys {missing} (jacta_rl.buffers)")
        return tensordict.select(*TRANSITION_KEYS)


class AbsorbingSuccess(Transform):
    """``("next", "absorbing")`` = ``("next", "terminated")`` | success (``is_success`` of ``("next", "reward")``)
    [..., 1] (without the success term when ``enabled`` is false: the paper's target, bootstrapping through
    success)."""

    def __init__(self, enabled: bool = True):
        super().__init__(in_keys=[("next", "terminated"), ("next", "reward")], out_keys=[("next", ABSORBING_KEY)])
        self.enabled = enabled

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        absorbing = tensordict.get(("next", "terminated"))
        if self.enabled:
            absorbing = absorbing | is_success(tensordict.get(("next", "reward")))
        tensordict.set(("next", ABSORBING_KEY), absorbing)
        return tensordict

    def _inv_call(self, tensordict: TensorDictBase) -> TensorDictBase:
        return self.forward(tensordict)


class DropInvalid(Transform):
    """On ``extend``: keeps only the rows of a flat batch [M] whose ``("next", "invalid")`` is false."""

    def __init__(self):
        super().__init__(in_keys=[("next", "invalid")])

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        return tensordict

    def _inv_call(self, tensordict: TensorDictBase) -> TensorDictBase:
        invalid = tensordict.get(("next", "invalid"), None)
        if invalid is None:
            return tensordict
        return tensordict[~invalid.reshape(tensordict.batch_size)]


class ExecutedAction(Transform):
    """On ``extend``: ``action`` becomes the action ``JactaEnv`` executed, clamped to [-1, 1] in float32 (a new
    tensor: the batch's own is left as it is)."""

    def __init__(self):
        super().__init__(in_keys=["action"])

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        return tensordict

    def _inv_call(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get("action")
        return tensordict.set("action", action.to(ACTION_DTYPE).clamp(-1.0, 1.0))


class NormalizerUpdate(Transform):
    """On ``extend``: ``normalizer.update`` with the rows' (observation, goal) [M, 2 x state]."""

    def __init__(self, normalizer: RunningNormalizer):
        super().__init__(in_keys=["observation", "goal"])
        self.normalizer = normalizer

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        return tensordict

    def _inv_call(self, tensordict: TensorDictBase) -> TensorDictBase:
        self.normalizer.update(torch.cat((tensordict["observation"], tensordict["goal"]), -1))
        return tensordict


def replay_transform(normalizer: RunningNormalizer, absorbing_success: bool = True) -> Compose:
    """Select the transition keys, drop invalid rows, store the executed action, mark absorbing transitions, update
    ``normalizer``, on every ``extend`` (in this order)."""
    # Compose.inv runs its transforms last to first
    return Compose(
        NormalizerUpdate(normalizer),
        AbsorbingSuccess(absorbing_success),
        ExecutedAction(),
        DropInvalid(),
        SelectTransitions(),
    )
