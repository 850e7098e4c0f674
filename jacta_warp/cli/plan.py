"""``jacta-plan task=<name> [key=value ...]``: run the batched planner and write a run folder.

Keys are those of ``PlannerConfig`` (configs/planner.yaml) plus:
    out=<dir>       run folder (default runs/plan/<task>_<UTC time>)
    resume=<dir>    continue the search saved in <dir>/search (budgets may be raised)
    render=<bool>   render the best path to best_path.gif (default true)
    quiet=<bool>    no progress bar

The run folder holds search/ (tree and state, memory-mapped), demos/ (TensorDict trajectories),
progress.png, summary.json and best_path.gif.

Under ``torchrun --nproc-per-node N`` (one host), rank r grows trees ``distributed.shard(n_trees)``
(a contiguous block starting at tree index i_r) on cuda:LOCAL_RANK (or the CPU) as the search
``n_trees=<its count> seed=<seed + i_r>``; with one process that is the search itself. The shards
tick in lockstep and stop together, by the budgets and threshold applied to all trees as in one
process. A shard is exactly (on the same device) that one-process search ticked as many times, so
the N-process run has the distribution of a one-process search of ``n_trees`` trees, but not its
trees (those depend on how many trees share one generator). Rank 0 gathers the shards and writes
the one run folder (search/rank_<r>/ per shard; demos, summary and plot of all trees); other ranks
write nothing.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import shlex
import sys
import time
from pathlib import Path

import torch

from jacta_warp import distributed
from jacta_warp.cli import pop_flag, run_cli
from jacta_warp.config import ConfigError
from jacta_warp.errors import RunFailed
from jacta_warp.files import replace_folder, write_json
from jacta_warp.planner.config import PlannerConfig, config_dict, load_planner_config, parse_overrides
from jacta_warp.planner.demos import DemoTarget, concat_demos, extract_demos, save_demos
from jacta_warp.planner.plots import plot_progress
from jacta_warp.planner.search import Search
from jacta_warp.render import render_gif_subprocess
from jacta_warp.sim import warp_quietly
from jacta_warp.task import Task, load_task


def demo_targets(search: Search) -> list[DemoTarget]:
    """Root -> best node per tree, plus (demo_mode per_goal) root -> closest node of every past goal."""
    goal_qpos, goal_qvel = search.task_goal_qpos.cpu(), search.task_goal_qvel.cpu()
    best = search.best_task_node.cpu().tolist()
    targets = [DemoTarget(t, n, goal_qpos[t], goal_qvel[t]) for t, n in enumerate(best) if n > 0]
    if search.config.demo_mode == "per_goal":
        for entry in search.goal_log:
            if entry["node"] > 0:
                targets.append(
                    DemoTarget(
                        entry["tree"],
                        entry["node"],
                        torch.tensor(entry["goal_qpos"]),
                        torch.tensor(entry["goal_qvel"]),
                    )
                )
    return targets


def solution_progress(task: Task) -> float:
    """Progress at which a tree counts as having a solution: 1 - the task's success threshold ε of Eq. 1."""
    return 1.0 - task.spec.success_threshold


def time_to_solution(history: list, threshold: float) -> list[dict | None]:
    """Per tree: search seconds and nodes when its progress first reached ``threshold``."""
    if not history:
        return []
    n_trees = len(history[0][3])
    out: list[dict | None] = [None] * n_trees
    for _, seconds, nodes, progress in history:
        for t in range(n_trees):
            if out[t] is None and progress[t] >= threshold:
                out[t] = {"seconds": seconds, "nodes": nodes[t]}
    return out


def merge_histories(histories: list[list]) -> list[tuple[int, float, list[int], list[float]]]:
    """Shard histories (tick, seconds, nodes, progress per tree; shards tick together) as one over all
    trees, with the largest search time of each tick."""
    return [
        (rows[0][0], max(r[1] for r in rows), [n for r in rows for n in r[2]], [p for r in rows for p in r[3]])
        for rows in zip(*histories, strict=True)
    ]


def check_nodes(added: int, valid: int, finite: int) -> None:
    """``RunFailed`` when the search's nodes beyond the roots (counts over all trees) are all invalid or all
    have a non-finite reward: its progress and demonstrations would mean nothing."""
    if added and not valid:
        raise RunFailed(
            f"every one of the {added} nodes the search added is invalid (non-finite state, beyond the task's "
            "sanity bounds, or contact capacity overflow): check the task's scene, start state and sanity bounds"
        )
    if valid and not finite:
        raise RunFailed(
            f"every one of the {valid} valid nodes has a non-finite reward: check the task's distance, proximity "
            "and reachability weights and the planner's reachability_min / reachability_regularization"
        )


def resume_folder(resume: Path) -> Path:
    """This rank's saved search in run folder ``resume`` (``search/``, or ``search/rank_<r>/`` of a run of
    several processes); the run must have had as many processes as this one."""
    saved = len(list((resume / "search").glob("rank_*"))) or 1
    if saved != distributed.world_size():
        raise ValueError(
            f"{resume} was planned by {saved} process(es): continue it with as many (torchrun --nproc-per-node {saved})"
        )
    return resume / "search" if saved == 1 else resume / "search" / f"rank_{distributed.rank()}"


def run(argv: list[str]) -> dict | None:
    """One planning run; returns the summary on rank 0 (None on other ranks, which write nothing)."""
    overrides = parse_overrides(argv)
    task_name = overrides.pop("task", None)
    if not task_name:
        raise ConfigError("command line", "task", "missing: use jacta-plan task=<name> [key=value ...]")
    out = overrides.pop("out", None)
    resume = overrides.pop("resume", None)
    render = pop_flag(overrides, "render", True)
    quiet = pop_flag(overrides, "quiet", False)
    config = load_planner_config(overrides)
    warp_quietly()
    task = load_task(str(task_name))
    # rank 0 waits for the slowest shard: its whole time budget, plus demo extraction
    timeout = dt.timedelta(seconds=config.max_seconds) + distributed.DEFAULT_TIMEOUT
    with distributed.process_group(config.device, timeout) as device:
        return plan(task, config, device, argv, out, resume, render, quiet)


def plan(
    task: Task,
    config: PlannerConfig,
    device: str,
    argv: list[str],
    out: str | None,
    resume: str | None,
    render: bool,
    quiet: bool,
) -> dict | None:
    """Rank r grows trees ``distributed.shard(n_trees)`` with seed ``seed + first tree index`` on
    ``device``, extracts their demos, and sends everything to rank 0, which writes the run folder."""
    world, main = distributed.world_size(), distributed.is_main()
    trees = distributed.shard(config.n_trees)
    local = dataclasses.replace(config, n_trees=len(trees), seed=config.seed + trees.start, device=device)
    stamp = dt.datetime.now(dt.UTC).strftime("%Y%m%d_%H%M%S")
    run_dir = Path(out or f"runs/plan/{task.name}_{stamp}")
    if main:
        run_dir.mkdir(parents=True, exist_ok=True)
        on = f" on {world} processes" if world > 1 else ""
        print(
            f"jacta-plan: {task.name}: building {config.n_trees} trees{on} "
            "(a model's first run compiles kernels, ~1 min)"
        )
    setup_start = time.perf_counter()
    search = Search.load(resume_folder(Path(resume)), task, local) if resume else Search(task, local)
    setup_seconds = time.perf_counter() - setup_start
    status = search.run(progress_bar=main and not quiet, combine=distributed.all_max)  # all shards stop together
    check_nodes(*(distributed.all_sum(n) for n in search.node_counts()))  # on every rank, so all stop together

    targets = demo_targets(search)
    n_best = int((search.best_task_node > 0).sum())  # demo_targets lists these first
    demo_part = None
    if targets:
        demos, replay_error = extract_demos(
            task, search.tree, targets, task.spec.success_threshold, search.device, search.sim.backend
        )
        demos = demos.cpu()
        demo_part = (demos[:n_best], demos[n_best:], float(replay_error.max()))
    best = int(status.progress.argmax())
    best_path = search.tree.path(best, int(search.best_task_node[best]))
    tensors, meta = search.snapshot()
    shard = {
        "trees": [trees.start, trees.stop],
        "seed": local.seed,
        "device": str(search.device),
        "device_name": torch.cuda.get_device_name(search.device) if search.device.type == "cuda" else "cpu",
        "stop_reason": status.reason,
        "setup_seconds": setup_seconds,
        "search_seconds": search.seconds,
        "ticks": search.ticks,
        "nodes": status.nodes.tolist(),
        "progress": status.progress.tolist(),
        "time_to_solution": time_to_solution(search.history, solution_progress(task)),
        "goal_action_fallbacks": search.goal_action_fallbacks.tolist(),
        "history": search.history,
        "search": (tensors.cpu(), meta),
        "demos": demo_part,
        "best_path_qpos": search.tree.data["qpos"][best, best_path].cpu().numpy(),
    }
    shards = distributed.gather_objects(shard)
    if not main:
        return None
    return write_run(task, config, argv, run_dir, render, shards)


def write_run(
    task: Task, config: PlannerConfig, argv: list[str], run_dir: Path, render: bool, shards: list[dict]
) -> dict:
    """Rank 0: the run folder of all shards (``plan``'s dicts in rank order); returns the summary."""
    world = len(shards)
    if world == 1:
        Search.write(run_dir / "search", *shards[0]["search"])
    else:  # search/rank_<r>/, one search folder per shard, renamed into place together
        with replace_folder(run_dir / "search") as tmp:
            for rank, shard in enumerate(shards):
                Search.write(tmp / f"rank_{rank}", *shard["search"])

    parts = [shard["demos"] for shard in shards if shard["demos"] is not None]
    demo_info: dict = {"count": 0}
    if parts:
        # every tree's best-node demo first (tree order), then the per-goal ones, as one process orders them
        demos = concat_demos([p[i] for i in (0, 1) for p in parts if p[i].batch_size[0] > 0])
        save_demos(demos, run_dir / "demos", task)
        success, lengths = demos["next", "success"][..., 0], demos["mask"].sum(1)
        demo_info = {
            "count": demos.batch_size[0],
            "steps": lengths.tolist(),
            "max_replay_error": max(p[2] for p in parts),
            # Eq. 1 at some step of the demo / at its last step
            "reaches_goal": success.any(1).tolist(),
            "ends_at_goal": success[torch.arange(success.shape[0]), lengths - 1].tolist(),
        }
    first = shards[0]
    label = first["device"] if world == 1 else f"{world} x {torch.device(first['device']).type}"
    plot_progress(
        merge_histories([s["history"] for s in shards]),
        run_dir / "progress.png",
        title=f"{task.name} ({label})",
        solution=solution_progress(task),
    )
    progress = [p for s in shards for p in s["progress"]]
    nodes = [n for s in shards for n in s["nodes"]]
    search_seconds = max(s["search_seconds"] for s in shards)
    summary = {
        "task": task.name,
        "device": first["device"],
        "device_name": first["device_name"],
        "date": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
        "command": shlex.join(["jacta-plan", *argv]),
        "config": config_dict(config),
        "stop_reason": first["stop_reason"],  # the same on every rank
        "setup_seconds": max(s["setup_seconds"] for s in shards),
        "search_seconds": search_seconds,
        "ticks": first["ticks"],
        "nodes": nodes,
        "node_expansions_per_s": sum(nodes) / max(search_seconds, 1e-9),
        "progress": progress,
        "median_progress": float(torch.tensor(progress).median()),
        "time_to_solution": [t for s in shards for t in s["time_to_solution"]],
        "solution_progress": solution_progress(task),
        # goal-directed actions whose one-step solve was singular or non-finite, taken as random, per tree
        "goal_action_fallbacks": [n for s in shards for n in s["goal_action_fallbacks"]],
        "demos": demo_info,
    }
    if world > 1:
        summary["world_size"] = world
        keep = ("trees", "seed", "device", "device_name", "setup_seconds", "search_seconds")
        summary["shards"] = [{key: s[key] for key in keep} for s in shards]
    if render and parts:
        best = int(torch.tensor(progress).argmax())
        owner = next(s for s in shards if s["trees"][0] <= best < s["trees"][1])
        try:
            backend = render_gif_subprocess(
                task, owner["best_path_qpos"], run_dir / "best_path.gif", fps=1.0 / task.action_time_step
            )
            summary["render"] = f"best_path.gif ({backend})"
        except RuntimeError as err:
            summary["render"] = f"not rendered: {err}"
            print(f"jacta-plan: best path not rendered: {err}", file=sys.stderr)
    write_json(run_dir / "summary.json", summary)
    on = f" on {world} processes" if world > 1 else ""
    print(
        f"jacta-plan: {task.name}: progress median {summary['median_progress']:.3f} "
        f"(trees {', '.join(f'{p:.3f}' for p in progress)}), {sum(nodes)} nodes in {search_seconds:.1f} s "
        f"(+{summary['setup_seconds']:.1f} s setup){on}, stop: {summary['stop_reason']}. Run folder: {run_dir}"
    )
    if not demo_info["count"]:
        print(
            f"jacta-plan: {task.name}: no demonstrations: no tree got closer to the goal than its start "
            "(raise max_nodes or max_seconds)"
        )
    return summary


def main(argv: list[str] | None = None) -> int:
    return run_cli("jacta-plan", run, argv)


if __name__ == "__main__":
    sys.exit(main())
