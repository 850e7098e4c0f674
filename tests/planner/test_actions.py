"""Action sampling and the proximity / goal-directed actions against independent numpy solutions."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from jacta_warp.planner.actions import (
    goal_directed_action,
    goal_direction,
    proximity_direction,
    random_directions,
    random_magnitudes,
    sample_types,
)


def _gen(seed: int = 0) -> torch.Generator:
    return torch.Generator().manual_seed(seed)


@pytest.mark.parametrize(("n_state", "nu"), [(4, 1), (8, 2), (14, 4)])
def test_goal_directed_action_is_the_regularised_least_squares_optimum(n_state: int, nu: int) -> None:
    batch, r = 6, 0.3
    rng = np.random.default_rng(n_state)
    jac = rng.normal(size=(batch, n_state, nu))
    offset = rng.normal(size=(batch, n_state))
    a0 = rng.normal(size=(batch, nu))
    q = rng.uniform(0.1, 2.0, size=n_state)
    q[::3] = 0.0  # some state dimensions do not count
    got, solved = goal_directed_action(*(torch.from_numpy(x) for x in (jac, offset, a0, q)), r)
    assert solved.all()
    sq, sr = np.sqrt(q)[:, None], math.sqrt(r)
    for b in range(batch):
        lhs = np.vstack((sq * jac[b], sr * np.eye(nu)))
        rhs = -np.concatenate((sq[:, 0] * offset[b], sr * a0[b]))
        delta = np.linalg.lstsq(lhs, rhs, rcond=None)[0]
        np.testing.assert_allclose(got[b].numpy(), a0[b] + delta, rtol=1e-9, atol=1e-10)


def _plain_solve(jac, offset, a0, q, r):
    """The goal-directed action as a plain (raising) solve: what every well-posed node must still get."""
    bt_q = jac.transpose(-1, -2) * q
    lhs = bt_q @ jac + r * torch.eye(jac.shape[-1], dtype=jac.dtype)
    rhs = (bt_q @ offset.unsqueeze(-1)).squeeze(-1) + r * a0
    return a0 - torch.linalg.solve(lhs, rhs.unsqueeze(-1)).squeeze(-1)


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
@pytest.mark.parametrize("r", [0.0, 1e-2])
def test_goal_directed_action_flags_degenerate_nodes_and_leaves_the_others_bit_for_bit(dtype, r) -> None:
    batch, n_state, nu = 12, 8, 3
    g = torch.Generator().manual_seed(5)
    jac = torch.randn(batch, n_state, nu, generator=g, dtype=dtype)
    offset = torch.randn(batch, n_state, generator=g, dtype=dtype)
    a0 = torch.randn(batch, nu, generator=g, dtype=dtype)
    q = torch.rand(n_state, generator=g, dtype=dtype) + 0.1
    jac[1] = 0.0  # out of contact: BᵀQB = 0, singular at r = 0
    jac[4, :, 2] = jac[4, :, 0]  # rank-deficient: two actuators move the state alike
    jac[4, :, 1] = 0.0
    jac[7, 3, 1] = torch.nan
    jac[9, 0, 0] = torch.inf
    offset[10, 2] = torch.nan
    a0[11, 0] = -torch.inf
    degenerate = {7, 9, 10, 11} | ({1, 4} if r == 0.0 else set())
    action, solved = goal_directed_action(jac, offset, a0, q, r)
    assert solved.tolist() == [i not in degenerate for i in range(batch)]
    assert torch.isfinite(action).all()
    assert (action[~solved] == 0).all()
    good = solved.nonzero().flatten()
    assert torch.equal(action[good], _plain_solve(jac[good], offset[good], a0[good], q, r))


def test_proximity_direction_by_hand() -> None:
    dsensor = torch.tensor([[[1.0, 2.0], [0.0, -1.0]], [[1.0, 2.0], [0.0, -1.0]], [[1.0, 0.0], [1.0, 0.0]]])
    sensor = torch.tensor([[3.0, 1.0], [0.0, 0.0], [2.0, -2.0]])
    direction, ok = proximity_direction(dsensor, sensor)
    # case 0: g = Dᵀd = (1·3 + 0·1, 2·3 - 1·1) = (3, 5); cases 1 and 2: g = 0
    assert torch.allclose(direction[0], -torch.tensor([3.0, 5.0]) / math.sqrt(34.0), atol=1e-7)
    assert ok.tolist() == [True, False, False]
    assert torch.isfinite(direction).all()


def test_random_directions_are_uniform_unit_vectors() -> None:
    n, nu = 20_000, 4
    d = random_directions((n,), nu, _gen(1))
    assert d.shape == (n, nu)
    assert torch.allclose(torch.linalg.vector_norm(d, dim=-1), torch.ones(n), atol=1e-5)
    assert d.mean(0).abs().max() < 0.02  # σ of a component mean: 0.5 / sqrt(n) = 0.0035
    assert (d.square().mean(0) - 1 / nu).abs().max() < 0.01  # isotropic: E[d_i²] = 1 / nu


def test_random_magnitudes_lie_in_range() -> None:
    alpha = torch.tensor([0.3, 0.1, 1.0])
    m = random_magnitudes(alpha, (50, 200), _gen(2))
    assert m.shape == (50, 200, 3)
    assert (m >= 0).all() and (m <= alpha).all()
    flat = m.reshape(-1, 3)
    assert torch.allclose(flat.mean(0), alpha / 2, rtol=0.02)
    assert (flat.max(0).values > 0.99 * alpha).all()


def test_sample_types_follow_the_distribution() -> None:
    draws = 120_000
    types = sample_types(torch.tensor([1.0, 1.0, 2.0, 2.0]), (300, 400), _gen(3))
    assert types.shape == (300, 400) and types.dtype == torch.int64
    freq = torch.bincount(types.flatten(), minlength=4).double() / draws
    assert (freq - torch.tensor([1 / 6, 1 / 6, 1 / 3, 1 / 3], dtype=torch.float64)).abs().max() < 0.006


def test_sample_types_never_draws_a_zero_weight() -> None:
    types = sample_types(torch.tensor([1.0, 0.0, 3.0, 1.0]), (50_000,), _gen(4))
    counts = torch.bincount(types, minlength=4)
    assert counts[1] == 0
    assert (counts[[0, 2, 3]] > 0).all()


def test_goal_direction_has_none_for_a_rounding_noise_optimum() -> None:
    """Out of contact with robot weight 0, a_0* + Δa_0 = a_0* - a_0* is zero up to rounding."""
    alpha = torch.tensor([0.4, 0.3])
    a0 = torch.tensor([[0.3, -0.1]])
    noise = goal_directed_action(torch.zeros(1, 4, 2), torch.ones(1, 4), a0, torch.ones(4), 1e-2)[0]
    actions = torch.cat((noise, torch.tensor([[3e-8, 0.0], [0.0, 0.0], [1e-3, -1e-3]])))
    direction, ok = goal_direction(actions, alpha)
    assert ok.tolist() == [False, False, False, True]
    torch.testing.assert_close(direction[3], torch.tensor([1.0, -1.0]) / 2**0.5)
