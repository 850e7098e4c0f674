"""Where a search stalls: the best node's distance to the task goal split into its weighted terms (issue 30).

Runs one CPU search of ``--trees`` trees (``Search`` in this process, the given ``key=value`` planner keys
over the defaults; a node budget, so the same seed grows the same trees whatever the machine's load) and
writes, per tree, the progress, the search seconds and nodes to ``--threshold``, and for the tree's best
node (the one closest to its task goal) each object coordinate's tangent-space difference to the goal and
its weighted square ``Q_d[i] * diff[i]^2`` (their sum is d^2), the node's depth and the object's pose, the
node's proximity distances and the closest each sensor came over the tree, and how many nodes moved the object
at all (by more than ``MOVED``). With
``--envs DIR`` the task is read from ``DIR/<task>`` (``$JACTA_ENVS``), e.g. the task files of an earlier
commit, so before and after can run with the same seeds::

    python -m benchmarks.plateau_terms allegro_hand --label after n_trees=5 batch_per_tree=8 max_nodes=600
    python -m benchmarks.plateau_terms allegro_hand --envs /tmp/envs_before --label before n_trees=5 ...

The JSON goes to ``benchmarks/results/plateau/<task>_<label>_cpu_<date>.json`` (or ``--out``).
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import sys
from pathlib import Path

import torch

from benchmarks.paper.store import finished, provenance
from jacta_warp.files import write_json
from jacta_warp.planner.config import load_planner_config, parse_overrides
from jacta_warp.state import qpos_difference, state_difference

DEFAULTS = {"device": "cpu", "n_trees": 5, "batch_per_tree": 8, "max_nodes": 600, "max_seconds": 7200.0, "seed": 1}
"""Planner keys unless given: the CPU acceptance's 5 trees of 8 chains, a node budget rather than a time one."""


def object_terms(task, qpos: torch.Tensor, qvel: torch.Tensor, goal_qpos, goal_qvel) -> dict:
    """Per object dof (position then velocity): tangent difference to the goal and its weighted square."""
    diff = state_difference(task.layout, qpos, qvel, goal_qpos, goal_qvel)
    weights = task.distance_weights
    dofs = torch.cat((task.object_dofs, task.nv + task.object_dofs))
    return {
        "diff": diff[dofs].tolist(),
        "weighted_square": (weights[dofs] * diff[dofs].square()).tolist(),
        "robot_weighted_square": float((weights * diff.square()).sum() - (weights[dofs] * diff[dofs].square()).sum()),
    }


MOVED = 1e-3
"""A node's object has moved when its pose differs from the start's by more than this (m or rad, any coordinate)."""


def qpos_moved(task, qpos: torch.Tensor, start_qpos: torch.Tensor) -> torch.Tensor:
    """[n] largest tangent-space change of the object's pose from the start, nodes [n, nq]."""
    diff = qpos_difference(task.layout, qpos, start_qpos.expand_as(qpos))
    return diff[:, task.object_dofs].abs().max(dim=1).values


def measure(task_name: str, overrides: dict, threshold: float) -> dict:
    from jacta_warp import load_task
    from jacta_warp.cli.plan import time_to_solution
    from jacta_warp.planner.search import Search

    task = load_task(task_name)
    keys = {**DEFAULTS, **overrides}
    keys.setdefault("capacity", keys["max_nodes"])
    keys.setdefault("progress_threshold", threshold)
    config = load_planner_config(keys)
    search = Search(task, config)
    status = search.run(progress_bar=False)
    data = search.tree.data
    trees = []
    for t, solution in enumerate(time_to_solution(search.history, threshold)):
        node = int(search.best_task_node[t])
        qpos, qvel = data["qpos"][t, node], data["qvel"][t, node]
        goal_qpos, goal_qvel = search.task_goal_qpos[t], search.task_goal_qvel[t]
        in_use = search.tree.in_use()[t] & data["valid"][t]
        moved = qpos_moved(task, data["qpos"][t][in_use], search.start_qpos[t])
        trees.append(
            {
                "progress": float(status.progress[t]),
                "nodes_object_moved": int((moved > MOVED).sum()),
                "closest_proximity": data["sensor"][t][in_use].min(dim=0).values.tolist(),
                "best_proximity": data["sensor"][t, node].tolist(),
                "solution": solution,
                "nodes": int(status.nodes[t]),
                "best_node": node,
                "best_depth": int(data["depth"][t, node]),
                "distance": float(search.best_task_distance[t]),
                "start_distance": float(search.start_distance[t]),
                "object_qpos": qpos[task.object_qpos].tolist(),
                "terms": object_terms(task, qpos, qvel, goal_qpos, goal_qvel),
            }
        )
    solved = [tree for tree in trees if tree["solution"] is not None]
    return {
        "task": task_name,
        "task_digest": task.digest,
        "config": {k: v for k, v in keys.items()},
        "object_dofs": task.object_dofs.tolist(),
        "object_weights": task.distance_weights[torch.cat((task.object_dofs, task.nv + task.object_dofs))].tolist(),
        "threshold": threshold,
        "stop_reason": status.reason,
        "ticks": search.ticks,
        "search_seconds": search.seconds,
        "solved": len(solved),
        "median_progress": float(torch.tensor([tree["progress"] for tree in trees]).median()),
        "trees": trees,
    }


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("task")
    parser.add_argument("keys", nargs="*", help="planner key=value overrides")
    parser.add_argument("--label", default="run")
    parser.add_argument("--envs", type=Path, default=None, help="read the task from this folder ($JACTA_ENVS)")
    parser.add_argument("--threshold", type=float, default=0.95)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_intermixed_args(argv)
    if args.envs is not None:
        os.environ["JACTA_ENVS"] = str(args.envs.resolve())
    result = provenance([], torch.device("cpu"))
    result["command"] = " ".join(["python -m benchmarks.plateau_terms", *argv])
    result["label"] = args.label
    result["envs"] = str(args.envs) if args.envs else None
    result.update(measure(args.task, parse_overrides(args.keys), args.threshold))
    result.update(finished())
    out = args.out or Path("benchmarks/results/plateau") / (
        f"{args.task}_{args.label}_cpu_{dt.datetime.now(dt.UTC):%Y%m%d}.json"
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    write_json(out, result)
    summary = ", ".join(f"{tree['progress']:.3f}" for tree in result["trees"])
    print(f"{args.task} {args.label}: {result['solved']}/{len(result['trees'])} at {args.threshold}; {summary}; {out}")


if __name__ == "__main__":
    main()
