"""``jacta-plan task=<name> [key=value ...]``: run the batched planner and write a run folder.

Keys are those of ``PlannerConfig`` (configs/planner.yaml) plus:
    out=<dir>       run folder (default runs/plan/<task>_<UTC time>)
    resume=<dir>    continue the search saved in <dir>/search (budgets may be raised)
    render=<bool>   render the best path to best_path.gif (default true)
    quiet=<bool>    no progress bar

The run folder holds search/ (tree and state, memory-mapped), demos/ (TensorDict trajectories),
progress.png, summary.json and best_path.gif.
"""

from __future__ import annotations

import datetime as dt
import sys
import time
from pathlib import Path

import torch

from jacta_warp.config import ConfigError
from jacta_warp.files import write_json
from jacta_warp.planner.config import config_dict, load_planner_config, parse_overrides
from jacta_warp.planner.demos import DemoTarget, extract_demos, save_demos
from jacta_warp.planner.plots import plot_progress
from jacta_warp.planner.search import Search
from jacta_warp.render import render_gif_subprocess
from jacta_warp.sim import warp_quietly
from jacta_warp.task import load_task

SOLUTION_PROGRESS = 0.95
"""Progress at which a tree counts as having a solution (1 - the success threshold ε of Eq. 1)."""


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


def run(argv: list[str]) -> dict:
    overrides = parse_overrides(argv)
    task_name = overrides.pop("task", None)
    if not task_name:
        raise ConfigError("command line", "task", "missing: use jacta-plan task=<name> [key=value ...]")
    out = overrides.pop("out", None)
    resume = overrides.pop("resume", None)
    render = bool(overrides.pop("render", True))
    quiet = bool(overrides.pop("quiet", False))
    config = load_planner_config(overrides)
    warp_quietly()
    task = load_task(str(task_name))
    stamp = dt.datetime.now(dt.UTC).strftime("%Y%m%d_%H%M%S")
    run_dir = Path(out or f"runs/plan/{task_name}_{stamp}")
    run_dir.mkdir(parents=True, exist_ok=True)

    print(f"jacta-plan: {task.name}: building {config.n_trees} trees (a model's first run compiles kernels, ~1 min)")
    setup_start = time.perf_counter()
    search = Search.load(Path(resume) / "search", task, config) if resume else Search(task, config)
    setup_seconds = time.perf_counter() - setup_start
    status = search.run(progress_bar=not quiet)
    search.save(run_dir / "search")

    targets = demo_targets(search)
    demo_info: dict = {"count": 0}
    if targets:
        demos, replay_error = extract_demos(task, search.tree, targets, task.spec.success_threshold, search.device)
        save_demos(demos.cpu(), run_dir / "demos")
        demo_info = {
            "count": len(targets),
            "steps": demos["mask"].sum(1).tolist(),
            "max_replay_error": float(replay_error.max()),
            "final_success": demos["next", "success"][..., 0].any(1).tolist(),
        }
    plot_progress(search.history, run_dir / "progress.png", title=f"{task.name} ({search.device})")
    progress = status.progress.tolist()
    nodes = status.nodes.tolist()
    summary = {
        "task": task.name,
        "device": str(search.device),
        "device_name": torch.cuda.get_device_name(search.device) if search.device.type == "cuda" else "cpu",
        "date": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
        "command": "jacta-plan " + " ".join(argv),
        "config": config_dict(config),
        "stop_reason": status.reason,
        "setup_seconds": setup_seconds,
        "search_seconds": search.seconds,
        "ticks": search.ticks,
        "nodes": nodes,
        "node_expansions_per_s": sum(nodes) / max(search.seconds, 1e-9),
        "progress": progress,
        "median_progress": float(torch.tensor(progress).median()),
        "time_to_solution": time_to_solution(search.history, SOLUTION_PROGRESS),
        "solution_progress": SOLUTION_PROGRESS,
        "demos": demo_info,
    }
    if render and targets:
        best = int(status.progress.argmax())
        path = search.tree.path(best, int(search.best_task_node[best]))
        qpos = search.tree.data["qpos"][best, path].cpu().numpy()
        try:
            backend = render_gif_subprocess(task, qpos, run_dir / "best_path.gif", fps=1.0 / task.action_time_step)
            summary["render"] = f"best_path.gif ({backend})"
        except RuntimeError as err:
            summary["render"] = f"not rendered: {err}"
            print(f"jacta-plan: best path not rendered: {err}", file=sys.stderr)
    write_json(run_dir / "summary.json", summary)
    print(
        f"jacta-plan: {task.name}: progress median {summary['median_progress']:.3f} "
        f"(trees {', '.join(f'{p:.3f}' for p in progress)}), {sum(nodes)} nodes in {search.seconds:.1f} s "
        f"(+{setup_seconds:.1f} s setup), stop: {status.reason}. Run folder: {run_dir}"
    )
    return summary


def main(argv: list[str] | None = None) -> int:
    try:
        run(list(sys.argv[1:] if argv is None else argv))
    except (ConfigError, ValueError) as err:
        print(f"jacta-plan: error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
