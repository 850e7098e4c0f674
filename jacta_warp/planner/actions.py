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


def normalize(v: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(v / ||v||, ||v|| > 0) over the last dimension."""
    norm = torch.linalg.vector_norm(v, dim=-1, keepdim=True)
    ok = norm.squeeze(-1) > 1e-9
    return v / norm.clamp_min(1e-12), ok


def proximity_direction(dsensor: torch.Tensor, sensor: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Descent direction of ½ dᵀd: -g/||g|| with g = (∂d/∂a)ᵀ d; dsensor [..., ns, nu], sensor [..., ns]."""
    g = (dsensor * sensor.unsqueeze(-1)).sum(-2)
    return normalize(-g)


def goal_directed_action(
    jacobian: torch.Tensor, offset: torch.Tensor, reference_action: torch.Tensor, q: torch.Tensor, r: float
) -> torch.Tensor:
    """a_0* + Δa_0 with Δa_0 = -(BᵀQB + R)⁻¹ (BᵀQ (f_0* ⊖ s_g) + R a_0*), the one-step optimum.

    Args:
        jacobian: B [..., 2nv, nu]; offset: f_0* ⊖ s_g [..., 2nv]; reference_action: a_0* [..., nu];
        q: diagonal of Q [2nv]; r: R = r·I.
    """
    bt_q = jacobian.transpose(-1, -2) * q
    nu = jacobian.shape[-1]
    lhs = bt_q @ jacobian + r * torch.eye(nu, device=jacobian.device, dtype=jacobian.dtype)
    rhs = (bt_q @ offset.unsqueeze(-1)).squeeze(-1) + r * reference_action
    delta = -torch.linalg.solve(lhs, rhs.unsqueeze(-1)).squeeze(-1)
    return reference_action + delta
