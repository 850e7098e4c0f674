"""Demonstrations: tree paths split to the base action step, as TorchRL-style TensorDict trajectories.

Each path (root -> target node) is replayed on the simulator backend that grew the tree, all paths in
parallel, with the tree's actions and step sizes; a k-step action becomes k base-step transitions
whose actions reproduce the same first-order-hold reference one base step at a time (segment j of
the k-step ramp is exactly the one-step ramp from setpoint_{j-1} to setpoint_j, so
a_j = setpoint_j - q_robot(start of j)).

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

This is the planner's file format, not replay-buffer data: steps past ``mask`` are padding and there is
no ``next/goal``. For a TorchRL buffer use ``jacta_rl.buffers.load_demo_transitions`` (the real steps,
flat, every transition key) or ``jacta_rl.collectors.PlannerCollector`` (episodes of the rollout horizon).

A saved demo folder also holds ``task.json`` (the task's name and content digest): ``load_demos`` with a
task refuses demonstrations of another task, or of other task files, and every load checks the layout,
finiteness and mask above (``check_demos``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import torch
from tensordict import TensorDict, pad

from jacta_warp.backends import make_sim
from jacta_warp.files import DataFileError, load_tensordict, read_json, save_tensordict
from jacta_warp.planner.rewards import weighted_distance
from jacta_warp.planner.tree import Tree
from jacta_warp.task import Task, as_task


@dataclass(frozen=True)
class DemoTarget:
    """One demonstration to extract: the path from the root of ``tree`` to ``node``, towards a goal."""

    tree: int
    node: int
    goal_qpos: torch.Tensor
    goal_qvel: torch.Tensor


def extract_demos(
    task: Task,
    tree: Tree,
    targets: list[DemoTarget],
    success_threshold: float,
    device: torch.device | str = "cpu",
    backend: str = "auto",
) -> tuple[TensorDict, torch.Tensor]:
    """Replay the paths of ``targets``: the demo TensorDict [n_demos, T] described above, and the
    replay error [n_demos], the largest qpos deviation between the replayed path and the tree's
    nodes (zero up to float rounding on the backend that grew the tree: every world's physics is
    deterministic).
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
    sim = make_sim(task, n, device, backend, max_action_steps=int(data["k"].max().clamp_min(1)))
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


DEMO_TASK_FILE = "task.json"
_FLAGS = ("success", "done", "terminated", "truncated")


def save_demos(demos: TensorDict, path: Path, task: Task) -> None:
    """Memory-mapped demos under ``path`` (temporary folder, then rename), with ``task.json`` naming the task
    they were planned for (name and content digest)."""
    save_tensordict(demos, path, {DEMO_TASK_FILE: {"task": task.name, "task_digest": task.digest}})


def load_demos(path: Path, task: Task | str | None = None) -> TensorDict:
    """Demos saved by ``save_demos``, checked by ``check_demos``; with ``task`` (a Task or a task name, as
    ``JactaEnv`` takes it), they must have been planned for it (same name and content digest). Anything else is a
    ``DataFileError`` naming the folder. The planner's padded layout (module docstring): for a replay buffer,
    ``jacta_rl.buffers.load_demo_transitions``."""
    path = Path(path)
    task = None if task is None else as_task(task)  # a name failed on task.name, an AttributeError
    if (path / "demos" / DEMO_TASK_FILE).is_file():
        raise DataFileError(path, f"is a jacta-plan run folder: give its demonstrations, {path / 'demos'}")
    demos = load_tensordict(path)
    meta = read_json(path / DEMO_TASK_FILE)
    if not isinstance(meta, dict) or not isinstance(meta.get("task"), str) or "task_digest" not in meta:
        raise DataFileError(path / DEMO_TASK_FILE, "expected {task: name, task_digest: digest}")
    if task is not None and meta["task"] != task.name:
        raise DataFileError(path, f"holds demonstrations of task {meta['task']!r}, not {task.name!r}")
    if task is not None and meta["task_digest"] != task.digest:
        raise DataFileError(
            path,
            f"was planned with other task files than those of {task.name!r} now (content digest "
            f"{str(meta['task_digest'])[:12]}, now {task.digest[:12]}: task.yaml or the scene changed): plan again",
        )
    check_demos(demos, path, task)
    return demos


def check_demos(demos: TensorDict, source: Path | str, task: Task | None = None) -> None:
    """The layout of the module docstring (sizes of ``task`` if given), every number finite, each ``mask`` row
    a run of >= 1 real steps from the start, no flag set past it, rewards -1 / 0 by success."""
    keys = ("observation", "goal", "action", "setpoint", "mask", ("next", "observation"), ("next", "reward"))
    missing = [k for k in (*keys, *(("next", f) for f in _FLAGS)) if k not in demos.keys(include_nested=True)]
    if missing or demos.batch_dims != 2:
        raise DataFileError(source, f"not planner demonstrations [n, T] (missing {missing})")
    n, steps = demos.batch_size
    if n == 0 or steps == 0:
        raise DataFileError(source, "holds no demonstrations")
    state = task.nq + task.nv if task is not None else demos["observation"].shape[-1]
    nu = task.nu if task is not None else demos["action"].shape[-1]
    expected = {"observation": (state,), "goal": (state,), "action": (nu,), "setpoint": (nu,), "mask": ()}
    expected |= {("next", "observation"): (state,), ("next", "reward"): (1,)} | {("next", f): (1,) for f in _FLAGS}
    for key, trailing in expected.items():
        value, name = demos.get(key), ".".join(key) if isinstance(key, tuple) else key
        flag = key == "mask" or (isinstance(key, tuple) and key[1] in _FLAGS)
        if tuple(value.shape[2:]) != trailing or (value.dtype == torch.bool) != flag:
            kind = "bool" if flag else "float"
            raise DataFileError(
                source, f"{name}: {value.dtype} {list(value.shape)}, expected {kind} [n, T, *{trailing}]"
            )
        if not flag and not value.isfinite().all():
            where = torch.nonzero(~value.isfinite())[0].tolist()
            raise DataFileError(source, f"{name}: non-finite value at {where} (demo, step, ...)")
    mask = demos["mask"]
    lengths = mask.sum(1)
    prefix = torch.arange(steps)[None, :] < lengths[:, None]
    bad = torch.nonzero((lengths < 1) | (mask != prefix).any(1)).flatten()
    if bad.numel():
        raise DataFileError(source, f"mask of demo {int(bad[0])} is not a run of real steps from step 0")
    for flag in _FLAGS:
        beyond = demos["next", flag][..., 0] & ~mask
        if beyond.any():
            i, t = torch.nonzero(beyond)[0].tolist()
            raise DataFileError(source, f"next.{flag} is set at step {t} of demo {i}, past its mask")
    reward = torch.where(demos["next", "success"], 0.0, -1.0)
    wrong = (demos["next", "reward"] != reward)[..., 0] & mask
    if wrong.any():
        i, t = torch.nonzero(wrong)[0].tolist()
        raise DataFileError(source, f"next.reward at step {t} of demo {i} is not Eq. 1's 0 (success) / -1")
