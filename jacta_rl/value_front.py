"""How far back from the goal a critic has learnt values: Q along planner demonstrations.

With sparse rewards (-1 per step until Eq. 1's success, absorbing success) and TD(0) targets from
target networks stepped once per cycle, value reaches a state k steps before the goal only after it
has reached the states k - 1 steps before it. ``value_along_demos`` measures where that front is:
the median Q(s, a_demo, g) of the demo transitions that lie k steps before their demo's end, beside
the value an optimal policy would have there, -(1 - γ^k) / (1 - γ). Where a critic's Q is flat at the
far end and carries no preference between actions, the actor gets no gradient towards the goal yet
(docs/learning.md: the paper's box_push).
"""

from __future__ import annotations

from collections.abc import Callable

import torch
from tensordict import TensorDictBase

Critic = Callable[[torch.Tensor, torch.Tensor, torch.Tensor], torch.Tensor]
"""Q(observation [M, nq + nv], goal [M, nq + nv], action [M, nu]) -> [M] or [M, 1]."""


def steps_to_end(done: torch.Tensor) -> torch.Tensor:
    """[M] int64: for flat demo transitions in demo order whose ``done`` [M] (or [M, 1]) marks each demo's
    last step, how many steps after each transition its demo ends (0 on the last step). Transitions after
    the last ``done`` belong to no finished demo and get -1."""
    done = done.reshape(-1).bool()
    index = torch.arange(done.numel(), device=done.device)
    ends = torch.where(done, index, torch.full_like(index, done.numel()))
    next_end = torch.flip(torch.cummin(torch.flip(ends, (0,)), 0).values, (0,))
    return torch.where(next_end < done.numel(), next_end - index, torch.full_like(index, -1))


def optimal_value(steps: torch.Tensor, gamma: float) -> torch.Tensor:
    """Return of reaching the goal ``steps`` + 1 actions from now: -(1 - γ^steps) / (1 - γ), the -1 rewards of
    the steps before the successful one (whose target is 0 under absorbing success)."""
    return -(1.0 - gamma ** steps.to(torch.float64)) / (1.0 - gamma)


@torch.no_grad()
def value_along_demos(critic: Critic, transitions: TensorDictBase, gamma: float, probe: float = 1.0) -> dict:
    """Median critic values of demo transitions (``jacta_rl.buffers.demo_transitions``) by steps before
    their demo's end.

    Returns lists over k = 0 .. K (K the longest demo minus one): ``steps_to_end``, ``count``, ``q_demo``
    (median Q of the demo's own action), ``q_spread`` (median over transitions of max - min of Q over the
    probe actions: the demo action, 0 and ±``probe`` on every action coordinate; ~0 where the critic
    prefers no action), and ``optimal`` (-(1 - γ^k) / (1 - γ)).
    """
    k = steps_to_end(transitions["next", "done"])
    keep = k >= 0
    if not bool(keep.any()):
        raise ValueError("value_along_demos: no demo ends in these transitions (no ('next', 'done') is set)")
    obs, goal, action = (transitions[key][keep] for key in ("observation", "goal", "action"))
    k = k[keep]
    probes = [action, torch.zeros_like(action), *(torch.full_like(action, s * probe) for s in (-1.0, 1.0))]
    q = torch.stack([critic(obs, goal, a).reshape(-1) for a in probes])  # [probes, M]
    spread = q.max(0).values - q.min(0).values
    steps = torch.arange(int(k.max()) + 1)
    rows = [(int((k == s).sum()), q[0][k == s], spread[k == s]) for s in steps.tolist()]
    return {
        "steps_to_end": steps.tolist(),
        "count": [n for n, _, _ in rows],
        "q_demo": [float(v.quantile(0.5)) if n else float("nan") for n, v, _ in rows],
        "q_spread": [float(d.quantile(0.5)) if n else float("nan") for n, _, d in rows],
        "optimal": optimal_value(steps, gamma).tolist(),
    }
