"""Goal sampling (paper Sec. 4.1): the (tree's) task goal with probability b_g, else uniform in the state box.

Quaternions are normalised and penetrating candidates are rejected with one batched collision check.
"""

from __future__ import annotations

import torch

from jacta_warp.backends import make_sim
from jacta_warp.state import normalize_quaternions
from jacta_warp.task import Task


class GoalSampler:
    """Draws goals for ``n_trees`` trees at once from ``candidates`` random states per tree."""

    def __init__(
        self,
        task: Task,
        n_trees: int,
        candidates: int,
        max_penetration: float,
        device: torch.device,
        backend: str = "auto",
    ):
        self.task = task
        self.n_trees = n_trees
        self.candidates = candidates
        self.max_penetration = max_penetration
        self.device = device
        self._checker = make_sim(task, n_trees * candidates, device, backend, max_action_steps=1)
        self._lower = torch.cat((task.qpos_lower, task.qvel_lower)).to(device)
        self._upper = torch.cat((task.qpos_upper, task.qvel_upper)).to(device)

    def task_goal(self) -> tuple[torch.Tensor, torch.Tensor]:
        """The task goal repeated per tree: qpos [T, nq], qvel [T, nv]."""
        t = self.task
        return (
            t.goal_qpos.to(self.device).expand(self.n_trees, -1).clone(),
            t.goal_qvel.to(self.device).expand(self.n_trees, -1).clone(),
        )

    def sample(
        self, bias: float, generator: torch.Generator, task_goal: tuple[torch.Tensor, torch.Tensor] | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """New goals qpos [T, nq], qvel [T, nv]: with probability ``bias``, and for a tree without a feasible
        candidate, the tree's task goal (``task_goal`` [T, nq], [T, nv]; default the nominal goal)."""
        t, n, c = self.task, self.n_trees, self.candidates
        u = torch.rand(n * c, self._lower.numel(), generator=generator, device=self.device)
        box = self._lower + u * (self._upper - self._lower)
        qpos = normalize_quaternions(t.layout, box[:, : t.nq])
        qvel = box[:, t.nq :]
        feasible = (self._checker.penetration(qpos) <= self.max_penetration).reshape(n, c)
        # the first feasible candidate of each tree (argmax of a bool picks the first True)
        first = feasible.int().argmax(dim=1)
        pick = torch.arange(n, device=self.device) * c + first
        goal_qpos, goal_qvel = task_goal if task_goal is not None else self.task_goal()
        use_random = feasible.any(dim=1) & (torch.rand(n, generator=generator, device=self.device) >= bias)
        goal_qpos = torch.where(use_random[:, None], qpos[pick], goal_qpos)
        goal_qvel = torch.where(use_random[:, None], qvel[pick], goal_qvel)
        return goal_qpos, goal_qvel
