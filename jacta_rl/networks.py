"""Actor and critic of Appendix B: 4 x 256 MLPs behind a running input normaliser.

The hidden layers are tanh by default (TorchRL ``MLP``'s default, which every result of this project used);
``activation="relu"`` gives the paper's Appendix B networks (``HIDDEN_ACTIVATIONS``). Measured on the CPU
(docs/learning.md, "Hidden activations"), ReLU learned slower here: planar_hand with 25 % demos, final success
0.2 and 0.1 against tanh's 0.6 and 0.6 (two seeds, six epochs).

The normaliser lives inside the networks (not as an env transform) because the replay buffer mixes
online transitions with planner demonstrations that never pass through the env: both must be
normalised identically, and the statistics travel with the checkpoint.

State and goal share one set of statistics (the goal is a state): with separate goal statistics a
task's fixed goal has zero spread, so it carries no information, and states near it lie many
standard deviations from where most data sits (a passive policy keeps the box at its start) and
are clipped together with states far past the goal.
"""

from __future__ import annotations

import torch
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.modules import MLP


class RunningNormalizer(nn.Module):
    """(x - mean) / std with statistics accumulated by ``update`` (Welford, batched); clipped to ±clip.

    Inputs are [..., groups * size]: ``groups`` blocks of the same ``size`` features (e.g. state and
    goal), which share the statistics: ``update`` counts each block as one sample and ``forward``
    normalises every block alike.
    """

    def __init__(self, size: int, eps: float = 1e-2, clip: float = 5.0, groups: int = 1):
        super().__init__()
        self.eps, self.clip, self.groups = eps, clip, groups
        self.register_buffer("count", torch.zeros(()))
        self.register_buffer("mean", torch.zeros(size))
        self.register_buffer("m2", torch.zeros(size))

    def _blocks(self, x: torch.Tensor) -> torch.Tensor:
        size = self.mean.numel()
        if x.shape[-1] != self.groups * size:
            raise ValueError(f"expected {self.groups} x {size} features, got {x.shape[-1]}")
        return x.reshape(*x.shape[:-1], self.groups, size)

    @torch.no_grad()
    def update(self, x: torch.Tensor) -> None:
        """Add samples x [..., groups * size] to the statistics."""
        x = self._blocks(x).reshape(-1, self.mean.numel()).to(self.mean)
        n = x.shape[0]
        if n == 0:
            return
        batch_mean = x.mean(0)
        delta = batch_mean - self.mean
        total = self.count + n
        self.mean += delta * n / total
        self.m2 += ((x - batch_mean) ** 2).sum(0) + delta**2 * self.count * n / total
        self.count.copy_(total)

    @property
    def std(self) -> torch.Tensor:
        var = self.m2 / self.count.clamp_min(1.0)
        return torch.sqrt(var + self.eps**2)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """x [..., groups * size] -> normalised and clipped, same shape."""
        return ((self._blocks(x) - self.mean) / self.std).clamp(-self.clip, self.clip).flatten(-2)


class _LogisticTanh(torch.autograd.Function):
    """tanh(x) = 2 sigmoid(2x) - 1 with tanh's own backward, grad (1 - y^2)."""

    @staticmethod
    def forward(ctx, x: torch.Tensor) -> torch.Tensor:
        y = torch.sigmoid(x * 2.0).mul_(2.0).sub_(1.0)
        ctx.save_for_backward(y)
        return y

    @staticmethod
    def backward(ctx, grad: torch.Tensor) -> torch.Tensor:
        (y,) = ctx.saved_tensors
        return torch.ops.aten.tanh_backward(grad, y)


LOGISTIC_TANH_MIN_ELEMENTS = 8192
"""Below this many elements the logistic form's fixed cost (a Python autograd function, three kernels) outweighs
its per-element gain: [2, 256] took 28 us that way against torch.tanh's 3 us."""


class Tanh(nn.Module):
    """The hidden tanh: ``torch.tanh``, but for large CPU tensors through the logistic function, 2 sigmoid(2x) - 1.

    torch's CPU tanh kernel took 205 us on a [256, 256] float32 tensor on one thread of the development machine,
    its sigmoid 30 us (a fifth of a DDPG update was tanh); the two agree within 2e-7 (absolute, float32), so a
    network computes the same function on either device and at any batch size."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if x.device.type != "cpu" or x.numel() < LOGISTIC_TANH_MIN_ELEMENTS:
            return torch.tanh(x)
        return _LogisticTanh.apply(x)


HIDDEN_ACTIVATIONS: dict[str, type[nn.Module]] = {"relu": nn.ReLU, "tanh": Tanh}
"""Activation of every hidden layer of actor and critic, by name (see the module docstring)."""
DEFAULT_ACTIVATION = "tanh"
"""The networks' and ``TrainConfig.activation``'s default."""


def hidden_activation(name: str) -> type[nn.Module]:
    """The module class of a hidden activation name (``HIDDEN_ACTIVATIONS``); another name is a ValueError."""
    if name not in HIDDEN_ACTIVATIONS:
        raise ValueError(f"activation must be one of {', '.join(HIDDEN_ACTIVATIONS)}, got {name!r}")
    return HIDDEN_ACTIVATIONS[name]


class Actor(nn.Module):
    """π(s, s_g) -> a in [-1, 1]^nu."""

    def __init__(
        self, state_dim: int, action_dim: int, hidden: int = 256, depth: int = 4, activation: str = DEFAULT_ACTIVATION
    ):
        super().__init__()
        self.normalizer = RunningNormalizer(state_dim, groups=2)  # state and goal share statistics
        self.mlp = MLP(
            in_features=2 * state_dim,
            out_features=action_dim,
            num_cells=[hidden] * depth,
            activation_class=hidden_activation(activation),
        )

    def forward(self, observation: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        return torch.tanh(self.mlp(self.normalizer(torch.cat((observation, goal), -1))))


class Critic(nn.Module):
    """Q(s, a, s_g); shares the actor's normaliser for (s, s_g)."""

    def __init__(
        self,
        normalizer: RunningNormalizer,
        state_dim: int,
        action_dim: int,
        hidden: int = 256,
        depth: int = 4,
        activation: str = DEFAULT_ACTIVATION,
    ):
        super().__init__()
        self.normalizer = normalizer
        self.mlp = MLP(
            in_features=2 * state_dim + action_dim,
            out_features=1,
            num_cells=[hidden] * depth,
            activation_class=hidden_activation(activation),
        )

    def forward(self, observation: torch.Tensor, goal: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.mlp(torch.cat((self.normalizer(torch.cat((observation, goal), -1)), action), -1))


def make_actor_critic(
    state_dim: int, action_dim: int, hidden: int = 256, depth: int = 4, activation: str = DEFAULT_ACTIVATION
) -> tuple[TensorDictModule, TensorDictModule]:
    """TensorDict modules: actor (observation, goal) -> action; critic (+ action) -> state_action_value."""
    actor = Actor(state_dim, action_dim, hidden, depth, activation)
    critic = Critic(actor.normalizer, state_dim, action_dim, hidden, depth, activation)
    return (
        TensorDictModule(actor, in_keys=["observation", "goal"], out_keys=["action"]),
        TensorDictModule(critic, in_keys=["observation", "goal", "action"], out_keys=["state_action_value"]),
    )
