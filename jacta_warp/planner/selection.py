"""Node selection by reward rank from a truncated Pareto distribution (paper Appendix A)."""

from __future__ import annotations

import torch


def pareto_rank_probabilities(n_nodes: int, beta: float) -> torch.Tensor:
    """P(i) = (i^-β - (i+1)^-β) / (1 - n^-β) for ranks i = 1 .. n-1 (the closed form; [n-1])."""
    i = torch.arange(1, n_nodes, dtype=torch.float64)
    return (i.pow(-beta) - (i + 1).pow(-beta)) / (1 - n_nodes ** (-beta))


def sample_pareto_ranks(
    n_nodes: torch.Tensor, beta: torch.Tensor, draws: int, generator: torch.Generator
) -> torch.Tensor:
    """Ranks (1 = best) for ``draws`` selections in each tree: [T], [T] -> [T, draws] int64.

    Inverse-CDF sample of the continuous truncated Pareto on [1, n], rounded down; a tree with a
    single node always gets rank 1.
    """
    u = torch.rand(n_nodes.shape[0], draws, generator=generator, device=n_nodes.device)
    n = n_nodes.to(torch.float64).clamp_min(1.0)[:, None]
    b = beta.to(torch.float64)[:, None]
    x = (1.0 - u.double() * (1.0 - n.pow(-b))).pow(-1.0 / b)
    return torch.minimum(x.floor().long(), (n_nodes[:, None] - 1).clamp_min(1))


def select_nodes(rewards: torch.Tensor, beta: torch.Tensor, draws: int, generator: torch.Generator) -> torch.Tensor:
    """Node indices [T, draws] chosen by reward rank; rewards [T, C] are -inf where no valid node is."""
    order = torch.sort(rewards, dim=1, descending=True, stable=True).indices
    n_valid = torch.isfinite(rewards).sum(1)
    ranks = sample_pareto_ranks(n_valid, beta, draws, generator)
    return torch.gather(order, 1, ranks - 1)
