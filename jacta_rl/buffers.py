"""Planner demonstrations for the replay buffer (Appendix B) and the schedules that mix them in.

``demo_episodes`` turns the planner's demos (``jacta_warp.planner.demos``) into episodes of exactly
the rollout horizon: long demos keep their last ``horizon`` transitions (they hold the reward
signal), short ones are padded at the front by repeating the start state with the action that holds
the robot where it is (relative command 0). The result has the keys (``ROLLOUT_KEYS``) and trailing shapes
of a ``JactaEnv`` rollout, so demo and online episodes go into one TorchRL replay buffer. Padding steps are
no planner transitions: ``demo_lengths`` counts the real ones of each episode.

``demo_transitions`` (and ``load_demo_transitions`` for a saved folder) is the form for a replay buffer
filled directly: the real steps only, flat [M], with every key of ``TRANSITION_KEYS``. The planner's own
layout (``jacta_warp.planner.demos.load_demos``) is padded past ``mask`` and has no ``("next", "goal")``,
so it must not go into a buffer as it is.

``DemoSchedule`` says how many of the ``n_rollouts`` episodes of a training cycle come from the
planner: a fixed ratio n_p / n_r, a ratio that decreases with the policy's success rate, or
demonstrations in the first epoch only.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import torch
from tensordict import TensorDict

from jacta_rl.env import SUCCESS_REWARD
from jacta_warp.planner.demos import load_demos
from jacta_warp.task import Task

TRANSITION_KEYS = ("observation", "goal", "action", ("next", "observation"), ("next", "goal"), ("next", "reward"))
TRANSITION_KEYS += (("next", "done"), ("next", "terminated"), ("next", "truncated"), ("next", "invalid"))
"""The keys every replay-buffer transition carries, from the env or from a demonstration (success is the Eq. 1
reward: ``jacta_rl.env.is_success``)."""
ROOT_DONE_KEYS = ("done", "terminated", "truncated", "invalid")
"""The done flags a rollout carries at the root too (those of the step before, as TorchRL's ``step_mdp`` moves
them; all false in a demonstration episode, which ends only at its last step)."""
ROLLOUT_KEYS = TRANSITION_KEYS + ROOT_DONE_KEYS
"""The keys of a ``JactaEnv`` rollout, and of TorchRL's ``Collector`` batches over it besides
``("collector", "traj_ids")``."""


def checked_count(value: int, what: str, low: int = 1) -> int:
    """``value`` as an int, a ValueError naming ``what`` unless an integer >= ``low`` (a bool is none)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < low:
        raise ValueError(f"{what} must be an integer >= {low}, got {value!r}")
    return int(value)


def demo_episodes(demos: TensorDict, horizon: int) -> TensorDict:
    """Demos [n, T] with ``mask`` -> episodes [n, horizon] with ``ROLLOUT_KEYS`` (cut at the front or padded with
    the start state)."""
    horizon = checked_count(horizon, "demo_episodes: horizon")
    n = demos.batch_size[0]
    lengths = demos["mask"].sum(1)
    if (lengths < 1).any():
        raise ValueError("a demonstration has no transitions")
    steps = torch.arange(horizon, device=lengths.device)
    # source index of output step j: lengths - horizon + j; negative means padding with the start state
    source = lengths[:, None] - horizon + steps[None, :]
    pad = source < 0
    index = source.clamp_min(0)
    out = {}
    for key in TRANSITION_KEYS:
        if key == ("next", "invalid"):  # a demonstration step is a real transition
            continue
        value = demos.get("goal") if key == ("next", "goal") else demos.get(key)
        gathered = torch.gather(
            value, 1, index.view(n, horizon, *[1] * (value.dim() - 2)).expand(n, horizon, *value.shape[2:])
        )
        out[key] = gathered
    start = demos["observation"][:, :1].expand(n, horizon, -1)
    pad3 = pad[..., None]
    out["observation"] = torch.where(pad3, start, out["observation"])
    out[("next", "observation")] = torch.where(pad3, start, out[("next", "observation")])
    out["action"] = torch.where(pad3, 0.0, out["action"])
    out[("next", "reward")] = torch.where(pad3, -1.0, out[("next", "reward")])
    last = (steps == horizon - 1)[None, :, None].expand(n, horizon, 1)
    out[("next", "done")] = last.clone()
    out[("next", "truncated")] = last.clone()
    out[("next", "terminated")] = torch.zeros_like(last)
    out[("next", "invalid")] = torch.zeros_like(last)
    for key in ROOT_DONE_KEYS:
        out[key] = torch.zeros_like(last)
    episodes = TensorDict({}, batch_size=[n, horizon], device=demos.device)
    for key, value in out.items():
        episodes.set(key, value)
    return episodes


def demo_lengths(demos: TensorDict, horizon: int) -> torch.Tensor:
    """[n] int64: the real (planner) transitions of each episode ``demo_episodes(demos, horizon)`` makes, the rest
    of its ``horizon`` steps being padding."""
    return demos["mask"].sum(1).clamp_max(horizon)


def demo_transitions(demos: TensorDict) -> TensorDict:
    """Demos [n, T] with ``mask`` -> their real steps [M = mask.sum()], ``TRANSITION_KEYS`` only, in demo order.

    ``("next", "goal")`` is the demo's goal, ``("next", "invalid")`` false; ``done``/``truncated`` mark each
    demo's last real step (as the planner writes them)."""
    mask = demos["mask"]
    if mask.dim() != 2:
        raise ValueError(f"expected demos [n, T] with mask [n, T], got mask of shape {tuple(mask.shape)}")
    real = demos[mask]
    out = TensorDict({}, batch_size=real.batch_size, device=demos.device)
    for key in TRANSITION_KEYS:
        if key == ("next", "goal"):
            out.set(key, real["goal"].clone())
        elif key == ("next", "invalid"):
            out.set(key, torch.zeros_like(real["next", "done"]))
        else:
            out.set(key, real.get(key))
    return out


def load_demo_transitions(path: str | Path, task: Task | str | None = None) -> TensorDict:
    """``demo_transitions`` of a saved demo folder, checked by ``load_demos`` (against ``task``, a Task or a task
    name, if given)."""
    return demo_transitions(load_demos(Path(path), task))


@dataclass(frozen=True)
class DemoSchedule:
    """How many of a cycle's episodes are planner demonstrations.

    strategy: ``fixed`` (ratio n_p / n_r every cycle), ``decreasing`` (ratio scaled by 1 - the last
    eval success rate) or ``initial`` (only demonstrations in epoch 0, none afterwards); ``none``
    for pure DDPG.
    """

    strategy: Literal["fixed", "decreasing", "initial", "none"] = "fixed"
    ratio: float = 0.25

    def __post_init__(self) -> None:
        if not 0.0 <= self.ratio <= 1.0:
            raise ValueError(f"ratio must lie in [0, 1], got {self.ratio}")

    def demo_count(self, n_rollouts: int, epoch: int, success_rate: float, cycle: int = 0) -> int:
        """Demonstration episodes among ``n_rollouts`` in cycle ``cycle`` of ``epoch``.

        Fractional expectations are met on average over cycles (floor of the running total).
        """
        if self.strategy == "none":
            return 0
        if self.strategy == "initial":
            return n_rollouts if epoch == 0 else 0
        ratio = self.ratio if self.strategy == "fixed" else self.ratio * (1.0 - success_rate)
        expected = ratio * n_rollouts
        return math.floor(expected * (cycle + 1)) - math.floor(expected * cycle)


def her_relabel(episodes: TensorDict, task, fraction: float, generator: torch.Generator) -> TensorDict:
    """Hindsight relabelling, "future" strategy: for ``fraction`` of the transitions of episodes
    [n, T], the goal becomes a state reached later in the same episode and the Eq. 1 reward is
    recomputed (distances relative to the episode's start state, as in the env)."""
    from jacta_warp.planner.rewards import weighted_distance

    n, t = episodes.batch_size
    device = episodes.device
    steps = torch.arange(t, device=device)
    future = steps[None] + (torch.rand(n, t, generator=generator, device=device) * (t - steps[None])).long()
    relabel = torch.rand(n, t, generator=generator, device=device) < fraction
    achieved = torch.gather(
        episodes["next", "observation"], 1, future.clamp_max(t - 1)[..., None].expand(n, t, episodes["goal"].shape[-1])
    )
    out = episodes.clone()
    goal = torch.where(relabel[..., None], achieved, episodes["goal"])
    out["goal"] = goal
    nq = task.nq
    start = episodes["observation"][:, :1].expand(n, t, -1)
    nxt = episodes["next", "observation"]
    d0 = weighted_distance(task, start[..., :nq], start[..., nq:], goal[..., :nq], goal[..., nq:]).clamp_min(1e-9)
    d = weighted_distance(task, nxt[..., :nq], nxt[..., nq:], goal[..., :nq], goal[..., nq:])
    success = (d / d0 <= task.spec.success_threshold)[..., None]
    out["next", "reward"] = torch.where(success, SUCCESS_REWARD, -1.0)
    if ("next", "goal") in out.keys(include_nested=True):
        out["next", "goal"] = goal
    return out
