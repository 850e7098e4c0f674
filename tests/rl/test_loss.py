"""Networks and the clipped DDPG loss: shapes, tanh range, normaliser statistics, target clipping."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from jacta_rl.loss import make_ddpg_loss, sync_target_normalizer, value_bounds
from jacta_rl.networks import LOGISTIC_TANH_MIN_ELEMENTS, RunningNormalizer, Tanh, make_actor_critic


def random_transitions(n: int, action_dim: int) -> TensorDict:
    """n transitions of a 4-dim state with zero actions and reward -1, never done."""
    return TensorDict(
        {
            "observation": torch.randn(n, 4),
            "goal": torch.randn(n, 4),
            "action": torch.zeros(n, action_dim),
            "next": {
                "observation": torch.randn(n, 4),
                "goal": torch.randn(n, 4),
                "reward": -torch.ones(n, 1),
                "done": torch.zeros(n, 1, dtype=torch.bool),
                "terminated": torch.zeros(n, 1, dtype=torch.bool),
            },
        },
        [n],
    )


def test_normalizer_matches_batch_statistics() -> None:
    norm = RunningNormalizer(3, eps=0.0)
    data = torch.randn(1000, 3) * torch.tensor([1.0, 2.0, 0.5]) + torch.tensor([3.0, -1.0, 0.0])
    for chunk in data.split(137):
        norm.update(chunk)
    torch.testing.assert_close(norm.mean, data.mean(0), atol=1e-5, rtol=0)
    torch.testing.assert_close(norm.std, data.std(0, unbiased=False), atol=1e-4, rtol=0)


def test_state_and_goal_share_normalizer_statistics() -> None:
    """A fixed goal far from the visited states stays distinguishable from states past it."""
    norm = RunningNormalizer(2, groups=2)
    states = torch.stack((torch.full((900,), 0.5), torch.randn(900)), -1)  # box mostly at its start
    goals = torch.tensor([1.5, 0.0]).expand(900, 2)
    norm.update(torch.cat((states, goals), -1))
    torch.testing.assert_close(norm.mean[0], torch.tensor(1.0))  # states and goals pooled
    x = norm(torch.tensor([[1.5, 0.0, 1.5, 0.0], [2.5, 0.0, 1.5, 0.0]]))
    torch.testing.assert_close(x[0, :2], x[0, 2:])  # a state equal to the goal normalises like it
    assert x[1, 0] > x[0, 0] + 1.0  # past the goal is not clipped onto the goal
    with pytest.raises(ValueError, match="2 x 2 features"):
        norm(torch.zeros(1, 3))


def test_actor_is_bounded_and_critic_scalar() -> None:
    actor, critic = make_actor_critic(state_dim=4, action_dim=2)
    td = TensorDict({"observation": 100 * torch.randn(8, 4), "goal": torch.randn(8, 4)}, [8])
    actor(td)
    assert td["action"].shape == (8, 2) and td["action"].abs().max() <= 1.0
    critic(td)
    assert td["state_action_value"].shape == (8, 1)
    assert sum(p.numel() for p in actor.parameters()) > 3 * 256 * 256, "four hidden layers of 256"


@pytest.mark.parametrize(("name", "module"), [("relu", torch.nn.ReLU), ("tanh", Tanh)])
def test_hidden_layers_use_the_named_activation(name: str, module: type) -> None:
    """tanh by default (TorchRL MLP's default, every result here); ReLU as the paper's Appendix B on request."""
    actor, critic = make_actor_critic(state_dim=4, action_dim=2, **({} if name == "tanh" else {"activation": name}))
    for net in (actor.module.mlp, critic.module.mlp):
        layers = list(net)
        assert [type(m) for m in layers if not isinstance(m, torch.nn.Linear)] == [module] * 4
        assert isinstance(layers[-1], torch.nn.Linear)
    with pytest.raises(ValueError, match="activation must be one of relu, tanh, got 'gelu'"):
        make_actor_critic(state_dim=4, action_dim=2, activation="gelu")


def test_the_hidden_tanh_is_tanh_in_value_and_gradient() -> None:
    """On the CPU it is computed through the logistic function (faster there): within 2e-7 of torch.tanh, also
    far in the saturated tails, and its gradient is tanh's."""
    x = torch.cat((torch.linspace(-30.0, 30.0, 100_001), torch.randn(10_000))).requires_grad_()
    assert x.numel() >= LOGISTIC_TANH_MIN_ELEMENTS, "the logistic form is tested"
    y = Tanh()(x)
    (grad,) = torch.autograd.grad(y, x, torch.ones_like(y))
    assert (y - torch.tanh(x)).abs().max() < 2e-7
    assert (grad - (1 - torch.tanh(x) ** 2)).abs().max() < 1e-6


def test_value_bounds_and_clipped_target() -> None:
    low, high = value_bounds(0.98, 75)
    assert low == pytest.approx(-(1 - 0.98**75) / 0.02) and high == 0.0
    actor, critic = make_actor_critic(4, 1)
    with torch.no_grad():
        critic.module.mlp[-1].bias.fill_(1e3)  # a wildly optimistic critic
    loss = make_ddpg_loss(actor, critic, gamma=0.98, horizon=75)
    td = random_transitions(16, action_dim=1)
    out = loss(td)
    assert (out["target_value"] <= 0.0).all(), "target clipped to the highest possible return"
    assert torch.isfinite(out["loss_actor"]) and torch.isfinite(out["loss_value"])


def test_action_penalty_adds_mean_squared_action() -> None:
    torch.manual_seed(0)
    actor, critic = make_actor_critic(4, 2)
    td = random_transitions(32, action_dim=2)
    plain = make_ddpg_loss(actor, critic, gamma=0.98, horizon=75, action_l2=0.0)(td.clone())["loss_actor"]
    penalised = make_ddpg_loss(actor, critic, gamma=0.98, horizon=75, action_l2=2.0)(td.clone())["loss_actor"]
    with torch.no_grad():
        squared = actor(td.select("observation", "goal").clone())["action"].pow(2).mean()
    assert squared > 0
    torch.testing.assert_close(penalised - plain, 2.0 * squared, rtol=1e-5, atol=1e-6)


def test_target_networks_read_the_live_normalizer() -> None:
    actor, critic = make_actor_critic(state_dim=4, action_dim=1, hidden=16, depth=1)
    loss = make_ddpg_loss(actor, critic, gamma=0.98, horizon=10)
    actor.module.normalizer.update(3.0 + torch.randn(64, 8))
    target_mean = loss.target_value_network_params["module", "normalizer", "mean"]
    assert not torch.allclose(target_mean, actor.module.normalizer.mean)  # targets are copies
    sync_target_normalizer(loss)
    for params in (loss.target_actor_network_params, loss.target_value_network_params):
        for name in ("count", "mean", "m2"):
            torch.testing.assert_close(params["module", "normalizer", name], getattr(actor.module.normalizer, name))


def test_a_batch_without_the_terminated_key_is_refused() -> None:
    # TorchRL's TD(0) reads ("next", "done") for a missing terminated key: a buffer without replay_transform then
    # trained with truncation as termination and success bootstrapped through, without a word
    actor, critic = make_actor_critic(4, 1)
    loss = make_ddpg_loss(actor, critic, gamma=0.98, horizon=75, terminated_key="absorbing")
    td = random_transitions(8, action_dim=1)
    with pytest.raises(KeyError, match=r"no \('next', 'absorbing'\), the key that stops bootstrapping .*transform"):
        loss(td)
    td.set(("next", "absorbing"), torch.zeros(8, 1, dtype=torch.bool))
    assert torch.isfinite(loss(td)["loss_value"])
    plain = make_ddpg_loss(actor, critic, gamma=0.98, horizon=75)
    with pytest.raises(KeyError, match=r"no \('next', 'terminated'\)"):
        plain(td.exclude(("next", "terminated")))
