"""Node rewards (paper Sec. 4.2, Appendix A): r = r_d + r_p + r_m, batched over any leading shape."""

from __future__ import annotations

import torch

from jacta_warp.state import qpos_difference, state_difference
from jacta_warp.task import Task


def weighted_distance(task: Task, qpos, qvel, goal_qpos, goal_qvel) -> torch.Tensor:
    """d(s, s_g) = ||s ⊖ s_g||_{Q_d} (tangent space, diagonal Q_d): [..., nq], [..., nv] -> [...]."""
    diff = state_difference(task.layout, qpos, qvel, goal_qpos, goal_qvel)
    weights = task.distance_weights.to(diff.device)
    return torch.sqrt((weights * diff.square()).sum(-1))


def goal_distance_ratio(task: Task, qpos, qvel, start_qpos, start_qvel, goal_qpos=None, goal_qvel=None) -> torch.Tensor:
    """d(s, s_g) / d(s_0, s_g) of Eq. 1 (success when <= the task's ε) against ``goal`` (default the task's nominal
    goal): [..., nq], [..., nv] for s, s_0 and s_g -> [...]."""
    goal_qpos = (task.goal_qpos if goal_qpos is None else goal_qpos).to(qpos.device, qpos.dtype)
    goal_qvel = (task.goal_qvel if goal_qvel is None else goal_qvel).to(qvel.device, qvel.dtype)
    d = weighted_distance(task, qpos, qvel, goal_qpos, goal_qvel)
    d0 = weighted_distance(task, start_qpos.to(goal_qpos), start_qvel.to(goal_qvel), goal_qpos, goal_qvel)
    return d / d0.clamp_min(1e-9)


def distance_reward(task: Task, qpos, qvel, goal_qpos, goal_qvel) -> torch.Tensor:
    """r_d = -d(s, s_g)."""
    return -weighted_distance(task, qpos, qvel, goal_qpos, goal_qvel)


def proximity_reward(sensor: torch.Tensor, weight: float) -> torch.Tensor:
    """r_p = -||d||_{Q_p} with Q_p = weight·I: [..., n_sensors] -> [...]."""
    return -torch.sqrt(weight * sensor.square().sum(-1))


def reachability_measure(task: Task, qpos, goal_qpos, jacobian: torch.Tensor, mu: float) -> torch.Tensor:
    """m = Δs_oᵀ (B_o B_oᵀ + μ I)⁻¹ Δs_o over the object's position dofs.

    The system is solved in float64: a finite-difference Jacobian across a contact that switches can hold
    entries of 1e3 and more, where μ vanishes next to B_o B_oᵀ in float32. A node whose system is still
    singular or non-finite gets the reference implementation's fallback, m = |Δs_o|² / μ.

    Args:
        qpos, goal_qpos: [..., nq]; jacobian: [..., 2 nv, nu] action-step Jacobian of the node.
    Returns:
        [...] the local Mahalanobis distance of the object to its goal (dtype of qpos).
    """
    dofs = task.object_dofs.to(qpos.device)
    delta = qpos_difference(task.layout, qpos, goal_qpos)[..., dofs].double()
    b_o = jacobian[..., dofs, :].double()
    eye = torch.eye(dofs.numel(), device=qpos.device, dtype=torch.float64)
    metric = b_o @ b_o.transpose(-1, -2) + mu * eye
    finite = torch.isfinite(metric).all(dim=(-1, -2))
    solved, info = torch.linalg.solve_ex(torch.where(finite[..., None, None], metric, eye), delta.unsqueeze(-1))
    measure = (delta * solved.squeeze(-1)).sum(-1)
    ok = finite & (info == 0) & torch.isfinite(measure)
    return torch.where(ok, measure, delta.square().sum(-1) / mu).to(qpos.dtype)


def reachability_reward(measure: torch.Tensor, weight: float, m_min: float) -> torch.Tensor:
    """r_m = -q_m log(max(m, m_min) / m_min)."""
    return -weight * torch.log(measure.clamp_min(m_min) / m_min)


def node_rewards(
    task: Task,
    qpos,
    qvel,
    sensor,
    jacobian,
    goal_qpos,
    goal_qvel,
    *,
    mu: float,
    m_min: float,
    proximity_weight: float | None = None,
    reachability_weight: float | None = None,
) -> dict[str, torch.Tensor]:
    """All three terms and their sum for nodes [...] and goals broadcastable to them; the weights Q_p = w I
    and q_m default to the task's."""
    w_p = task.spec.proximity.weight if proximity_weight is None else proximity_weight
    w_m = task.spec.reachability_weight if reachability_weight is None else reachability_weight
    r_d = distance_reward(task, qpos, qvel, goal_qpos, goal_qvel)
    r_p = proximity_reward(sensor, w_p)
    m = reachability_measure(task, qpos, goal_qpos.expand_as(qpos), jacobian, mu)
    r_m = reachability_reward(m, w_m, m_min)
    return {"reward": r_d + r_p + r_m, "reward_distance": r_d, "reward_proximity": r_p, "reward_reachability": r_m}
