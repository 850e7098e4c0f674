"""Node selection: truncated Pareto rank probabilities, rank sampling and reward-ordered selection."""

from __future__ import annotations

import math

import pytest
import torch

from jacta_warp.planner.selection import pareto_rank_probabilities, sample_pareto_ranks, select_nodes

DRAWS = 200_000
FREQ_TOL = 0.005  # ~4.5 standard errors of a frequency estimated from 200k draws (σ <= 0.0011)


def _gen(seed: int = 0) -> torch.Generator:
    return torch.Generator().manual_seed(seed)


def test_rank_probabilities_closed_form_by_hand() -> None:
    # n = 4, β = 1: P(i) = (1/i - 1/(i+1)) / (1 - 1/4) for i = 1, 2, 3
    expected = torch.tensor([(1 - 1 / 2) / 0.75, (1 / 2 - 1 / 3) / 0.75, (1 / 3 - 1 / 4) / 0.75], dtype=torch.float64)
    assert torch.allclose(pareto_rank_probabilities(4, 1.0), expected, atol=1e-12)
    # n = 3, β = 2: P(1) = (1 - 1/4) / (1 - 1/9), P(2) = (1/4 - 1/9) / (1 - 1/9)
    expected = torch.tensor([(3 / 4) / (8 / 9), (5 / 36) / (8 / 9)], dtype=torch.float64)
    assert torch.allclose(pareto_rank_probabilities(3, 2.0), expected, atol=1e-12)


@pytest.mark.parametrize(("n", "beta"), [(4, 1.0), (10, 1.2), (50, 0.2), (1000, 0.05)])
def test_rank_probabilities_sum_to_one(n: int, beta: float) -> None:
    p = pareto_rank_probabilities(n, beta)
    assert (p > 0).all()
    assert math.isclose(float(p.sum()), 1.0, abs_tol=1e-12)


@pytest.mark.parametrize(("n", "beta"), [(10, 1.2), (50, 0.2)])
def test_sampled_rank_frequencies_match_probabilities(n: int, beta: float) -> None:
    ranks = sample_pareto_ranks(torch.tensor([n]), torch.tensor([beta]), DRAWS, _gen(1))[0]
    assert ranks.dtype == torch.int64
    assert int(ranks.min()) >= 1 and int(ranks.max()) <= n - 1
    freq = torch.bincount(ranks, minlength=n)[1:n].double() / DRAWS
    i = torch.arange(1, n, dtype=torch.float64)
    expected = (i.pow(-beta) - (i + 1).pow(-beta)) / (1 - n ** (-beta))
    assert (freq - expected).abs().max() < FREQ_TOL


def test_single_node_tree_always_gets_rank_one() -> None:
    n_nodes = torch.tensor([1, 1, 5])
    ranks = sample_pareto_ranks(n_nodes, torch.tensor([0.2, 2.0, 1.0]), 1000, _gen(2))
    assert ranks.shape == (3, 1000)
    assert (ranks[:2] == 1).all()
    assert (ranks[2] >= 1).all() and (ranks[2] <= 4).all()


def test_larger_beta_is_greedier() -> None:
    n = 100
    betas = torch.tensor([0.05, 0.2, 1.2, 2.0])
    ranks = sample_pareto_ranks(torch.full((4,), n), betas, DRAWS, _gen(3))
    p_best = (ranks == 1).double().mean(1)
    assert (p_best.diff() > 0).all()
    expected = torch.tensor([(1 - 2 ** (-b)) / (1 - n ** (-b)) for b in betas.tolist()], dtype=torch.float64)
    assert (p_best - expected).abs().max() < FREQ_TOL


def test_select_nodes_maps_rank_to_reward_order_and_skips_invalid() -> None:
    inf = float("inf")
    rewards = torch.tensor(
        [
            [0.5, -inf, 2.0, -1.0, -inf, 1.0],  # best-first order: 2, 5, 0, 3
            [-inf, -inf, 3.0, -inf, -inf, -inf],  # a single valid node
            [0.1, 0.4, 0.3, 0.2, -0.5, 0.0],  # best-first order: 1, 2, 3, 0, 5, 4
        ]
    )
    best_first = torch.tensor([[2, 5, 0, 3, -1, -1], [2, -1, -1, -1, -1, -1], [1, 2, 3, 0, 5, 4]])
    beta = torch.tensor([0.3, 1.0, 0.2])
    draws = 5000
    chosen = select_nodes(rewards, beta, draws, _gen(4))
    ranks = sample_pareto_ranks(torch.tensor([4, 1, 6]), beta, draws, _gen(4))  # same random stream
    assert torch.equal(chosen, torch.gather(best_first, 1, ranks - 1))
    assert torch.isfinite(torch.gather(rewards, 1, chosen)).all()
    assert (chosen[1] == 2).all()
    assert set(chosen[0].tolist()) <= {2, 5, 0, 3}
