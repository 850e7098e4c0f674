"""Finite-difference Jacobians of the whole action step, from perturbation worlds in one rollout.

For N nodes with nu actuators, ``expand_for_jacobian`` lays out P = 1 + nu (forward) or 1 + 2 nu
(centred) worlds per node: the nominal action, then ``+eps e_i`` (and ``-eps e_i``). After one
simulator rollout of those worlds (possibly concatenated with other worlds of the same call),
``jacobian_from_rollout`` takes differences in tangent space:

    B      [N, 2 nv, nu]         ∂(qpos ⊖, qvel) at the end of the action / ∂action
    dsensor [N, n_sensors, nu]   ∂ proximity distances at the end / ∂action

Choice of eps: MuJoCo Warp runs in float32, so the rounding error of a difference is about
1e-7·|s| / eps while the truncation error of a forward difference grows like eps; eps = 1e-3 (joint
units: mm or mrad) balances the two for states of order one (see tests/test_jacobian.py). The mujoco
backend simulates in float64 and hands out float32 unless built with ``dtype=torch.float64``, so a
planner's Jacobians have the same rounding on both backends.
"""

from __future__ import annotations

import math

import torch
from tensordict import TensorDict

from jacta_warp.simulator import Simulator
from jacta_warp.state import state_difference
from jacta_warp.task import Task

DEFAULT_EPS = 1e-3


def worlds_per_node(nu: int, centred: bool) -> int:
    """P: rollout worlds needed for one node's Jacobian."""
    return 1 + (2 * nu if centred else nu)


def expand_for_jacobian(
    state: TensorDict, action: torch.Tensor, k: torch.Tensor, eps: float = DEFAULT_EPS, centred: bool = False
) -> tuple[TensorDict, torch.Tensor, torch.Tensor]:
    """Perturbation worlds for N nodes: ([N], [N, nu], [N] or an int) -> ([N P], [N P, nu], [N P]), node-major."""
    _check_eps(eps)
    if not isinstance(action, torch.Tensor) or action.ndim != 2:
        found = list(action.shape) if isinstance(action, torch.Tensor) else type(action).__name__
        raise ValueError(f"action must be a tensor [N, nu], got {found}")
    n, nu = action.shape
    if isinstance(k, int) and not isinstance(k, bool):
        k = torch.full((n,), k, dtype=torch.int64, device=action.device)
    if not isinstance(k, torch.Tensor) or tuple(k.shape) != (n,):
        found = list(k.shape) if isinstance(k, torch.Tensor) else repr(k)
        raise ValueError(f"k must be an int or a tensor [{n}] (one per node of action), got {found}")
    if tuple(state.batch_size) != (n,):
        raise ValueError(f"state is for {list(state.batch_size)} nodes, action for [{n}]")
    p = worlds_per_node(nu, centred)
    eye = torch.eye(nu, device=action.device, dtype=action.dtype) * eps
    offsets = [torch.zeros(1, nu, device=action.device, dtype=action.dtype), eye]
    if centred:
        offsets.append(-eye)
    offsets = torch.cat(offsets)  # [P, nu]
    actions = (action[:, None, :] + offsets[None]).reshape(n * p, nu)
    states = state.unsqueeze(1).expand(n, p).reshape(n * p)
    return states.clone(), actions, k.repeat_interleave(p)


def jacobian_from_rollout(
    task: Task, result: TensorDict, nu: int, eps: float = DEFAULT_EPS, centred: bool = False
) -> TensorDict:
    """Differences of a rollout over ``expand_for_jacobian`` worlds: TensorDict [N].

    Keys: ``B`` [N, 2nv, nu], ``dsensor`` [N, n_sensors, nu], ``qpos``/``qvel``/``sensor`` of the
    nominal end state, and ``valid`` [N] (every world of the node stayed valid).
    """
    _check_eps(eps)
    p = worlds_per_node(nu, centred)
    n = result.batch_size[0] // p
    grouped = result.reshape(n, p)
    nominal = grouped[:, 0]
    plus = grouped[:, 1 : 1 + nu]
    minus = grouped[:, 1 + nu :] if centred else nominal.unsqueeze(1).expand(n, nu)
    step = 2 * eps if centred else eps
    layout = task.layout
    d_state = state_difference(layout, plus["qpos"], plus["qvel"], minus["qpos"], minus["qvel"]) / step
    d_sensor = (plus["sensor"] - minus["sensor"]) / step
    return TensorDict(
        {
            "B": d_state.transpose(1, 2),
            "dsensor": d_sensor.transpose(1, 2),
            "qpos": nominal["qpos"],
            "qvel": nominal["qvel"],
            "sensor": nominal["sensor"],
            "valid": grouped["valid"].all(dim=1),
        },
        batch_size=[n],
    )


def _check_eps(eps: float) -> None:
    """The finite-difference step is a finite number > 0 (0 divided by zero: non-finite Jacobians, silently)."""
    if isinstance(eps, bool) or not isinstance(eps, int | float) or not (math.isfinite(eps) and eps > 0):
        raise ValueError(f"eps must be a finite number > 0 (joint units), got {eps!r}")


def control_jacobian(
    sim: Simulator,
    state: TensorDict,
    action: torch.Tensor,
    k: torch.Tensor,
    eps: float = DEFAULT_EPS,
    centred: bool = False,
) -> TensorDict:
    """Action-step Jacobians of N nodes in one rollout of ``sim`` (``sim.nworld`` must be N·P)."""
    n, nu = action.shape
    p = worlds_per_node(nu, centred)
    if sim.nworld != n * p:
        raise ValueError(
            f"a Jacobian of {n} nodes needs {n * p} worlds ({p} per node, centred={centred}); sim has {sim.nworld}"
        )
    states, actions, ks = expand_for_jacobian(state, action, k, eps, centred)
    result = sim.rollout(states, actions, ks)
    return jacobian_from_rollout(sim.task, result, nu, eps, centred)
