"""The planner's four action types (paper Sec. 4.4, Appendix A), batched.

Every function works on any leading shape. An action is ``direction ∘ magnitude`` with a unit
``direction`` [..., nu] and ``0 <= magnitude <= α_max`` per actuator, in joint units.
"""

from __future__ import annotations

import torch

RANDOM, CONTINUATION, PROXIMITY, GOAL_DIRECTED = 0, 1, 2, 3
ACTION_TYPES = ("random", "continuation", "proximity", "goal_directed")


def sample_types(weights: torch.Tensor, shape: tuple[int, ...], generator: torch.Generator) -> torch.Tensor:
    """Action type per selection from the task's distribution p_a ([4] weights) -> [*shape] int64."""
    probs = (weights / weights.sum()).to(generator.device)
    flat = torch.multinomial(probs, int(torch.Size(shape).numel()), replacement=True, generator=generator)
    return flat.reshape(shape)


def random_directions(shape: tuple[int, ...], nu: int, generator: torch.Generator) -> torch.Tensor:
    """Uniform unit vectors on the sphere: [*shape, nu]."""
    g = torch.randn(*shape, nu, generator=generator, device=generator.device)
    return g / torch.linalg.vector_norm(g, dim=-1, keepdim=True).clamp_min(1e-12)


def random_magnitudes(alpha_max: torch.Tensor, shape: tuple[int, ...], generator: torch.Generator) -> torch.Tensor:
    """Uniform in [0, α_max] per actuator: [*shape, nu]."""
    u = torch.rand(*shape, alpha_max.numel(), generator=generator, device=generator.device)
    return u * alpha_max


def normalize(v: torch.Tensor, min_norm: float | torch.Tensor = 1e-9) -> tuple[torch.Tensor, torch.Tensor]:
    """(v / ||v||, ||v|| > min_norm) over the last dimension: a shorter v has no direction."""
    norm = torch.linalg.vector_norm(v, dim=-1, keepdim=True)
    ok = norm.squeeze(-1) > min_norm
    return v / norm.clamp_min(1e-12), ok


GOAL_ACTION_MIN_FRACTION = 1e-6
"""A goal-directed action shorter than this fraction of ||α_max|| has no direction (``goal_direction``)."""


def goal_direction(action: torch.Tensor, alpha_max: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(action / ||action||, has a direction) over the last dimension of goal-directed actions [..., nu].

    An action shorter than ``GOAL_ACTION_MIN_FRACTION`` · ||α_max|| ([nu] joint units) has none: where the
    Jacobian has no rank towards the goal (a hand out of contact, robot weights 0), the one-step optimum
    a_0* + Δa_0 is zero up to rounding (~1e-8 in float32), and normalising that noise would pick an
    arbitrary direction and pass it off as goal-directed."""
    return normalize(action, GOAL_ACTION_MIN_FRACTION * torch.linalg.vector_norm(alpha_max))


def proximity_direction(dsensor: torch.Tensor, sensor: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Descent direction of ½ dᵀd: -g/||g|| with g = (∂d/∂a)ᵀ d; dsensor [..., ns, nu], sensor [..., ns]."""
    g = (dsensor * sensor.unsqueeze(-1)).sum(-2)
    return normalize(-g)


def goal_directed_action(
    jacobian: torch.Tensor, offset: torch.Tensor, reference_action: torch.Tensor, q: torch.Tensor, r: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """a_0* + Δa_0 with Δa_0 = -(BᵀQB + R)⁻¹ (BᵀQ (f_0* ⊖ s_g) + R a_0*), the one-step optimum.

    A rank-deficient Jacobian is expected input (a robot out of contact or at a joint limit; with
    ``r = 0`` then BᵀQB is singular), and so is a non-finite one. Such a node gets no action instead of
    an error: every system is solved on its own in one batched call without raising, and the nodes
    whose system is non-finite, singular or whose solution is non-finite come back as zeros with
    ``solved`` False, so that the caller can fall back (the planner takes a random direction). The
    other nodes' actions are exactly those of a plain solve.

    Args:
        jacobian: B [..., 2nv, nu]; offset: f_0* ⊖ s_g [..., 2nv]; reference_action: a_0* [..., nu];
        q: diagonal of Q [2nv]; r: R = r·I.

    Returns:
        action [..., nu] (joint units) and solved [...] bool.
    """
    bt_q = jacobian.transpose(-1, -2) * q
    nu = jacobian.shape[-1]
    eye = torch.eye(nu, device=jacobian.device, dtype=jacobian.dtype)
    lhs = bt_q @ jacobian + r * eye
    rhs = (bt_q @ offset.unsqueeze(-1)).squeeze(-1) + r * reference_action
    finite = torch.isfinite(lhs).all(dim=(-1, -2)) & torch.isfinite(rhs).all(dim=-1)
    # a non-finite system is swapped for the identity, so the factorisation sees only finite input
    lhs = torch.where(finite[..., None, None], lhs, eye)
    rhs = torch.where(finite[..., None], rhs, 0.0)
    solution, info = torch.linalg.solve_ex(lhs, rhs.unsqueeze(-1))
    delta = -solution.squeeze(-1)
    action = reference_action + delta
    solved = finite & (info == 0) & torch.isfinite(action).all(dim=-1)
    return torch.where(solved[..., None], action, 0.0), solved
