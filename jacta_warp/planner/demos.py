"""Demonstrations: tree paths split to the base action step, as TorchRL-style TensorDict trajectories.

Each path (root -> target node) is replayed in a BatchedSim, all paths in parallel, with the tree's
actions and step sizes; a k-step action becomes k base-step transitions whose actions reproduce the
same first-order-hold reference one base step at a time (segment j of the k-step ramp is exactly the
one-step ramp from setpoint_{j-1} to setpoint_j, so a_j = setpoint_j - q_robot(start of j)).

Layout, [n_demos, T] with ``mask`` marking the real steps of shorter demos:

    observation       [n, T, nq + nv]   state s_t = (qpos, qvel)
    goal              [n, T, nq + nv]   goal state s_g of the demo
    action            [n, T, nu]        relative position command / α_max (the policy's [-1, 1] scale)
    setpoint          [n, T, nu]        commanded position before the step (first-order-hold start)
    mask              [n, T]            step exists
    next/observation  [n, T, nq + nv]
    next/reward       [n, T, 1]         Eq. 1: 0 if d(s_t+1, s_g) / d(s_0, s_g) <= ε else -1
    next/success      [n, T, 1]
    next/done, next/terminated, next/truncated  [n, T, 1]  (the last real step is truncated)
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import torch
from tensordict import TensorDict, pad

from jacta_warp.files import load_tensordict, save_tensordict
from jacta_warp.planner.rewards import weighted_distance
from jacta_warp.planner.tree import Tree
from jacta_warp.sim import BatchedSim
from jacta_warp.task import Task


@dataclass(frozen=True)
class DemoTarget:
    """One demonstration to extract: the path from the root of ``tree`` to ``node``, towards a goal."""

    tree: int
    node: int
    goal_qpos: torch.Tensor
    goal_qvel: torch.Tensor


def extract_demos(
    task: Task, tree: Tree, targets: list[DemoTarget], success_threshold: float, device: torch.device | str = "cpu"
) -> tuple[TensorDict, torch.Tensor]:
    """Replay the paths of ``targets``: the demo TensorDict [n_demos, T] described above, and the
    replay error [n_demos], the largest qpos deviation between the replayed path and the tree's
    nodes (zero up to float rounding: every world's physics is deterministic).
    """
    if not targets:
        raise ValueError("no demonstration targets")
    device = torch.device(device)
    paths = [tree.path(t.tree, t.node) for t in targets]
    n, length = len(paths), max(len(p) for p in paths) - 1
    if min(len(p) for p in paths) < 2:
        raise ValueError("a demonstration target is a root node: its path has no action")
    data = tree.data.to(device)
    rows = torch.tensor([t.tree for t in targets], device=device)
    padded = torch.tensor([p + [p[-1]] * (length + 1 - len(p)) for p in paths], device=device)  # [n, L+1]
    steps = torch.tensor([len(p) - 1 for p in paths], device=device)
    nodes = data[rows[:, None].expand_as(padded), padded]  # [n, L+1]
    sim = BatchedSim(task, n, device, max_action_steps=int(data["k"].max().clamp_min(1)))
    state = nodes[:, 0].select("qpos", "qvel", "act", "setpoint").clone()
    obs, next_obs, actions, setpoints, valid, errors = [], [], [], [], [], torch.zeros(n, device=device)
    alpha = task.action_magnitude.to(device)
    robot = task.robot_qpos.to(device)
    for i in range(1, length + 1):
        child = nodes[:, i]
        active = i <= steps
        k = torch.where(active, child["k"], 1).int()
        action = torch.where(active[:, None], child["action"], 0.0)
        out = sim.rollout(state, action, k, record_steps=True)
        s = out["steps"]
        before_qpos = torch.cat((state["qpos"][:, None], s["qpos"][:, :-1]), dim=1)
        before_qvel = torch.cat((state["qvel"][:, None], s["qvel"][:, :-1]), dim=1)
        before_set = torch.cat((state["setpoint"][:, None], s["setpoint"][:, :-1]), dim=1)
        for j in range(s.batch_size[1]):
            real = active & (j < k)
            obs.append(torch.cat((before_qpos[:, j], before_qvel[:, j]), -1))
            next_obs.append(torch.cat((s["qpos"][:, j], s["qvel"][:, j]), -1))
            actions.append((s["setpoint"][:, j] - before_qpos[:, j, robot]) / alpha)
            setpoints.append(before_set[:, j])
            valid.append(real)
        errors = torch.where(active, torch.maximum(errors, (out["qpos"] - child["qpos"]).abs().amax(-1)), errors)
        state = out.select("qpos", "qvel", "act", "setpoint")
    # compact each demo's real steps to the front
    valid_t = torch.stack(valid, 1)
    order = torch.sort((~valid_t).int(), dim=1, stable=True).indices

    def take(x: list[torch.Tensor]) -> torch.Tensor:
        stacked = torch.stack(x, 1)
        return torch.gather(stacked, 1, order.view(n, -1, *([1] * (stacked.dim() - 2))).expand_as(stacked))

    mask = take(valid)
    t_max = int(mask.sum(1).max())
    observation, next_observation = take(obs)[:, :t_max], take(next_obs)[:, :t_max]
    mask = mask[:, :t_max]
    goal = torch.stack([torch.cat((t.goal_qpos, t.goal_qvel)).to(device) for t in targets])
    goal = goal[:, None].expand(n, t_max, -1)
    nq = task.nq
    start = observation[:, :1]
    d0 = weighted_distance(task, start[..., :nq], start[..., nq:], goal[:, :1, :nq], goal[:, :1, nq:]).clamp_min(1e-12)
    d = weighted_distance(task, next_observation[..., :nq], next_observation[..., nq:], goal[..., :nq], goal[..., nq:])
    success = ((d / d0 <= success_threshold) & mask)[..., None]  # past a demo's end: no step, no success
    last = torch.arange(t_max, device=device)[None] == (mask.sum(1, keepdim=True) - 1)
    end = (last & mask)[..., None]
    demos = TensorDict(
        {
            "observation": observation,
            "goal": goal.clone(),
            "action": take(actions)[:, :t_max],
            "setpoint": take(setpoints)[:, :t_max],
            "mask": mask,
            "next": TensorDict(
                {
                    "observation": next_observation,
                    "reward": torch.where(success, 0.0, -1.0),
                    "success": success,
                    "done": end,
                    "terminated": torch.zeros_like(end),
                    "truncated": end,
                },
                batch_size=[n, t_max],
            ),
        },
        batch_size=[n, t_max],
    )
    return demos, errors


def concat_demos(parts: list[TensorDict]) -> TensorDict:
    """Demos [n_i, T_i] of several extractions as one [sum n_i, max T_i], shorter ones padded with
    zeros (``mask`` and every flag False there)."""
    length = max(part.batch_size[1] for part in parts)
    return torch.cat([pad(part, [0, 0, 0, length - part.batch_size[1]]) for part in parts], dim=0)


def save_demos(demos: TensorDict, path: Path) -> None:
    """Memory-mapped demos under ``path`` (temporary folder, then rename)."""
    save_tensordict(demos, path)


def load_demos(path: Path) -> TensorDict:
    return load_tensordict(Path(path))
