"""One cycle's DDPG updates (Alg. 3) with no host round trip inside: eager, fused, or one CUDA graph.

A cycle draws all its minibatches at once: ``updates x batch_size`` indices into the replay storage, uniform with
replacement, from the updater's own generator on the learner's device, and gathers them in one read. Every mode
consumes the same draws, so the modes differ only in how the same losses are computed. Losses are summed on the
device; the caller reads the sums once per cycle, and a non-finite sum is the NaN guard's signal.

Modes (``UPDATE_MODES``; ``resolve_update_mode`` picks one for ``auto``):

- ``eager``: TorchRL's ``DDPGLoss`` (``jacta_rl.loss.PenalisedDDPGLoss``) on each minibatch, torch's default Adam.
- ``fused``: the same two losses as plain tensor code over the live networks and copies of them bound to the loss
  module's target parameters. One actor forward serves the actor loss and its action penalty (the TorchRL loss runs
  the actor twice), the critic's weight gradients are computed for the value loss alone (each loss back-propagates
  into its own parameters only, as ``DDPGLoss``'s detached critic parameters do), and Adam is torch's fused kernel.
  TorchRL swaps functional parameters into its modules on every call, which the CPU pays for.
- ``graph`` (CUDA only): the fused cycle captured once as one CUDA graph over static minibatch buffers and replayed
  every cycle: a cycle is then one gather and one graph launch. The first cycle runs fused, which creates the
  optimiser state the capture needs; anything that replaces a captured tensor (``reset``, loading optimiser state)
  makes the next cycle capture again.

The Polyak step of the target networks and the copy of the live normaliser statistics into them stay with the
caller (``Trainer.update``): once per cycle, outside the updates.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Iterable
from typing import Literal

import torch
from tensordict import TensorDictBase
from torch import nn

from jacta_rl.loss import PenalisedDDPGLoss, value_bounds

UpdateMode = Literal["auto", "eager", "fused", "graph"]
UPDATE_MODES: tuple[str, ...] = ("auto", "eager", "fused", "graph")
LOSS_KEYS = ("loss_actor", "loss_value")
"""The order of the loss sums ``DDPGUpdater.run`` returns."""


def resolve_update_mode(mode: str, device: torch.device, data_parallel: bool = False) -> str:
    """The mode that runs: ``auto`` is ``graph`` on CUDA in one process, else ``fused``. ``graph`` needs CUDA and one
    process (the gradient all-reduce of data-parallel training runs between backward and step, outside any graph)."""
    if mode not in UPDATE_MODES:
        raise ValueError(f"update_mode must be one of {', '.join(UPDATE_MODES)}, got {mode!r}")
    if mode == "auto":
        return "graph" if device.type == "cuda" and not data_parallel else "fused"
    if mode == "graph" and device.type != "cuda":
        raise ValueError(f"update_mode=graph captures a CUDA graph and needs device=cuda, got device={device}")
    if mode == "graph" and data_parallel:
        raise ValueError("update_mode=graph cannot run under torchrun (its per-update all-reduce); use fused")
    return mode


def make_optimizers(
    loss: PenalisedDDPGLoss, mode: str, actor_lr: float, critic_lr: float
) -> tuple[torch.optim.Adam, torch.optim.Adam]:
    """Adam for the actor's and the critic's parameters of ``loss``: torch's default for ``eager``, the fused kernel
    for ``fused`` and ``graph`` (capturable there)."""
    kernel = {} if mode == "eager" else {"fused": True, "capturable": mode == "graph"}
    return (
        torch.optim.Adam(loss.actor_network_params.values(True, True), lr=actor_lr, **kernel),
        torch.optim.Adam(loss.value_network_params.values(True, True), lr=critic_lr, **kernel),
    )


def configure_optimizer(optim: torch.optim.Optimizer, mode: str) -> None:
    """After ``load_state_dict``, which restores the saved run's kernel flags: set those of ``mode`` (as
    ``make_optimizers``) on every parameter group, and keep the step counts where that kernel reads them."""
    fused = mode != "eager"
    for group in optim.param_groups:
        group.update(fused=True if fused else None, foreach=None, capturable=mode == "graph")
        for param in group["params"]:
            state = optim.state.get(param, {})
            if "step" in state:
                step = torch.as_tensor(state["step"], dtype=torch.float32)
                state["step"] = step.to(param.device) if fused else step.cpu()


def _bound_copy(module: nn.Module, params: TensorDictBase) -> nn.Module:
    """A copy of TensorDict module ``module`` whose parameters and buffers are the tensors of ``params`` (the loss
    module's target parameters): the copy reads every in-place update of them (Polyak steps, loading)."""
    bound = copy.deepcopy(module)
    params.to_module(bound)
    return bound.module


class DDPGUpdater:
    """``updates`` DDPG steps per ``run`` on minibatches of a replay buffer, in one of ``UPDATE_MODES``.

    Args:
        loss: the loss module of ``jacta_rl.loss.make_ddpg_loss`` over ``jacta_rl.networks`` actor and critic.
        actor_optim, critic_optim: their optimisers (``make_optimizers``).
        gamma, horizon: the discount and the episode length (the value clipping range, ``value_bounds``).
        mode: ``eager``, ``fused`` or ``graph`` (resolved: ``resolve_update_mode``).
        generator: draws the minibatch indices; on the learner's device.
        after_backward: called with the parameters between backward and the optimiser steps (data-parallel
            gradient averaging); not with ``graph``.
    """

    def __init__(
        self,
        loss: PenalisedDDPGLoss,
        actor_optim: torch.optim.Optimizer,
        critic_optim: torch.optim.Optimizer,
        *,
        gamma: float,
        horizon: int,
        mode: str,
        generator: torch.Generator,
        after_backward: Callable[[Iterable[torch.Tensor]], None] | None = None,
    ):
        if mode not in UPDATE_MODES[1:]:
            raise ValueError(f"DDPGUpdater: mode must be one of {', '.join(UPDATE_MODES[1:])}, got {mode!r}")
        if mode == "graph" and after_backward is not None:
            raise ValueError("DDPGUpdater: a graph update cannot call after_backward (it runs inside the graph)")
        self.loss, self.mode, self.generator = loss, mode, generator
        self.actor_optim, self.critic_optim = actor_optim, critic_optim
        self.after_backward = after_backward
        self.gamma = gamma
        self.low, self.high = value_bounds(gamma, horizon)
        self.actor = loss.actor_network.module
        self.critic = loss.value_network.module
        self.target_actor = _bound_copy(loss.actor_network, loss.target_actor_network_params)
        self.target_critic = _bound_copy(loss.value_network, loss.target_value_network_params)
        self.actor_params = [p for p in loss.actor_network_params.values(True, True) if p.requires_grad]
        self.critic_params = [p for p in loss.value_network_params.values(True, True) if p.requires_grad]
        """The parameters each loss back-propagates into (the normaliser statistics are buffers)."""
        self.terminated_key = ("next", loss.tensor_keys.terminated)
        self.reward_key = ("next", loss.tensor_keys.reward)
        self._stream = torch.cuda.Stream(generator.device) if mode == "graph" else None
        """The side stream of the graph's warm-up cycle and of its capture."""
        self._graph: torch.cuda.CUDAGraph | None = None
        self._static: dict[str, torch.Tensor] = {}
        self._sums: torch.Tensor | None = None
        self._warm = False

    def reset(self) -> None:
        """Forget the captured graph (call after replacing parameters or optimiser state); the next cycle warms up
        and captures again."""
        self._graph, self._static, self._sums, self._warm = None, {}, None, False

    # ------------------------------------------------------------------------- sampling
    def sample(self, storage, size: int, updates: int, batch_size: int) -> TensorDictBase:
        """``[updates, batch_size]`` transitions of ``storage`` (its first ``size`` rows), one gather."""
        device = self.generator.device
        index = torch.randint(0, size, (updates * batch_size,), generator=self.generator, device=device)
        return storage[index].reshape(updates, batch_size)

    def _fused_inputs(self, batch: TensorDictBase) -> dict[str, torch.Tensor]:
        """The tensors the fused losses read, [updates, batch, ...]; rewards and absorbing flags [updates, batch]."""
        return {
            "observation": batch.get("observation"),
            "goal": batch.get("goal"),
            "action": batch.get("action"),
            "next_observation": batch.get(("next", "observation")),
            "next_goal": batch.get(("next", "goal")),
            "reward": batch.get(self.reward_key).reshape(batch.batch_size),
            "continues": (~batch.get(self.terminated_key)).reshape(batch.batch_size).to(torch.float32),
        }

    # ------------------------------------------------------------------------- one cycle
    def run(self, storage, size: int, updates: int, batch_size: int) -> torch.Tensor:
        """``updates`` steps on minibatches of ``batch_size`` drawn from the first ``size`` rows of ``storage``;
        the sums of (loss_actor, loss_value) over the steps, [2] on the device (not read here)."""
        batch = self.sample(storage, size, updates, batch_size)
        if self.mode == "eager":
            return self._eager(batch)
        inputs = self._fused_inputs(batch)
        if self.mode == "fused":
            return self._fused(inputs)
        if not self._warm:
            return self._warm_up(inputs)
        if self._graph is None or any(self._static[k].shape != v.shape for k, v in inputs.items()):
            self._capture(inputs)
        for key, value in inputs.items():
            self._static[key].copy_(value)
        self._graph.replay()
        return self._sums.clone()

    def _eager(self, batch: TensorDictBase) -> torch.Tensor:
        sums = torch.zeros(2, device=self.generator.device)
        for minibatch in batch.unbind(0):
            losses = self.loss(minibatch)  # the actor loss sees detached critic parameters
            self.actor_optim.zero_grad()
            self.critic_optim.zero_grad()
            (losses["loss_actor"] + losses["loss_value"]).backward()
            self._steps()
            sums += torch.stack([losses[key].detach() for key in LOSS_KEYS])
        return sums

    def _fused(self, inputs: dict[str, torch.Tensor]) -> torch.Tensor:
        sums = torch.zeros(2, device=self.generator.device)
        for i in range(inputs["observation"].shape[0]):
            loss_actor, loss_value = self._losses({key: value[i] for key, value in inputs.items()})
            self.actor_optim.zero_grad(set_to_none=False)
            self.critic_optim.zero_grad(set_to_none=False)
            loss_value.backward(inputs=self.critic_params)
            loss_actor.backward(inputs=self.actor_params)
            self._steps()
            sums += torch.stack((loss_actor.detach(), loss_value.detach()))
        return sums

    def _losses(self, x: dict[str, torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor]:
        """(actor loss, value loss) of one minibatch, as ``PenalisedDDPGLoss`` with the clipped TD(0) target."""
        with torch.no_grad():
            next_action = self.target_actor(x["next_observation"], x["next_goal"])
            next_value = self.target_critic(x["next_observation"], x["next_goal"], next_action).squeeze(-1)
            target = (x["reward"] + self.gamma * x["continues"] * next_value).clamp(self.low, self.high)
        value = self.critic(x["observation"], x["goal"], x["action"]).squeeze(-1)
        loss_value = (value - target).pow(2).mean()
        action = self.actor(x["observation"], x["goal"])
        loss_actor = -self.critic(x["observation"], x["goal"], action).squeeze(-1).mean()
        if self.loss.action_l2 > 0:
            loss_actor = loss_actor + self.loss.action_l2 * action.pow(2).mean()
        return loss_actor, loss_value

    def _steps(self) -> None:
        if self.after_backward is not None:
            self.after_backward(self.loss.parameters())
        self.actor_optim.step()
        self.critic_optim.step()

    def _warm_up(self, inputs: dict[str, torch.Tensor]) -> torch.Tensor:
        """One fused cycle on the capture's stream: creates the optimiser state and the gradients (and the stream's
        cuBLAS workspace) that the capture then finds in place."""
        self._stream.wait_stream(torch.cuda.current_stream(self._stream.device))
        with torch.cuda.stream(self._stream):
            sums = self._fused(inputs)
        torch.cuda.current_stream(self._stream.device).wait_stream(self._stream)
        self._warm = True
        return sums

    def _capture(self, inputs: dict[str, torch.Tensor]) -> None:
        """Capture one fused cycle over static copies of ``inputs`` (the capture itself computes nothing)."""
        self._static = {key: value.clone() for key, value in inputs.items()}
        torch.cuda.synchronize(self._stream.device)
        self._graph = torch.cuda.CUDAGraph()
        with torch.cuda.graph(self._graph, stream=self._stream):
            self._sums = self._fused(self._static)
