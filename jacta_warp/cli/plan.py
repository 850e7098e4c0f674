"""``jacta-plan task=<name> [key=value ...]``: run the batched planner and write a run folder.

Keys are those of ``PlannerConfig`` (configs/planner.yaml) plus:
    out=<dir>         run folder (default: the resume= folder, else runs/plan/<task>_<UTC time>)
    resume=<dir>      continue the search saved in <dir>/search exactly, with its configuration
                      (keys given here override it: budgets may be raised)
    overwrite=<bool>  replace a run already in out= (default false: such a folder is refused)
    render=<bool>     render the best path to best_path.gif (default true)
    quiet=<bool>      no progress bar

The run folder holds search/ (tree and state, memory-mapped), demos/ (TensorDict trajectories),
progress.png, best_path.gif, run.json and, written last, summary.json (``jacta_warp.run_folder``:
lock, overwrite rule, commit marker). The search is saved to search/ every ``checkpoint_seconds``
of search time and when SIGINT or SIGTERM stops it (after the tick in progress; exit code 130).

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

import contextlib
import dataclasses
import datetime as dt
import shlex
import sys
import time
from pathlib import Path

import torch

from jacta_warp import distributed
from jacta_warp.backends import resolve_backend
from jacta_warp.cli import pop_flag, run_cli
from jacta_warp.config import ConfigError
from jacta_warp.errors import RunFailed
from jacta_warp.files import DataFileError, current_folder, read_json, replace_folder
from jacta_warp.interrupt import Interrupted, StopRequest
from jacta_warp.planner.config import PATH_KEYS, PlannerConfig, config_dict, load_planner_config, parse_overrides
from jacta_warp.planner.demos import DemoTarget, concat_demos, extract_demos, save_demos
from jacta_warp.planner.plots import plot_progress
from jacta_warp.planner.search import Search, SearchStatus
from jacta_warp.render import render_gif_subprocess
from jacta_warp.run_folder import RunFolder, RunFolderError, RunKind, open_on_main, same_folder
from jacta_warp.task import Task, load_task

PLAN_RUN = RunKind("jacta-plan", outputs=("search", "demos", "progress.png", "best_path.gif"))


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


def quiet_warp() -> None:
    """``jacta_warp.sim.warp_quietly`` again if warp is loaded; otherwise nothing (importing ``jacta_warp.sim``
    silences warp, and a run on the mujoco backend never imports it)."""
    sim = sys.modules.get("jacta_warp.sim")
    if sim is not None:
        sim.warp_quietly()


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


def saved_searches(resume: Path) -> list[Path]:
    """The search folders of run folder ``resume`` (``search/``, or ``search/rank_<r>/`` per process of a
    run of several), read-only even mid-swap (``files.current_folder``); a missing or unreadable
    snapshot is a ``RunFolderError`` naming it."""
    if not resume.is_dir():
        raise RunFolderError(f"resume={resume}: no such folder")
    search = current_folder(resume / "search")
    if search is None:
        raise RunFolderError(
            f"resume={resume} holds no search snapshot ({resume / 'search'} is missing): "
            "a run interrupted before its first snapshot cannot be continued"
        )
    ranks = sorted(search.glob("rank_*"), key=lambda p: int(p.name.removeprefix("rank_")))
    return ranks or [search]


def read_search_meta(search: Path) -> dict:
    """``search.json`` of a saved search; missing, corrupt or foreign is a ``DataFileError`` naming the file."""
    path = search / "search.json"
    meta = read_json(path)
    if not isinstance(meta, dict) or "config" not in meta:
        raise DataFileError(path, "not the metadata of a jacta-plan search")
    return meta


def resume_config(resume: Path) -> dict:
    """The configuration of the run saved in ``resume``, for keys the command line leaves out: the whole
    run's (``run_config``), or for a search saved before it was recorded, that of its one process."""
    searches = saved_searches(resume)
    meta = read_search_meta(searches[0])
    if "run_config" in meta:
        return meta["run_config"]
    return meta["config"] if len(searches) == 1 else {}


def resume_folder(resume: Path) -> Path:
    """This rank's saved search in run folder ``resume``; the run must have had as many processes as this one."""
    searches = saved_searches(resume)
    if len(searches) != distributed.world_size():
        saved = len(searches)
        raise RunFolderError(
            f"{resume} was planned by {saved} process(es): continue it with as many (torchrun --nproc-per-node {saved})"
        )
    folder = searches[distributed.rank()]
    read_search_meta(folder)
    return folder


def write_search(path: Path, snapshots: list[tuple]) -> None:
    """Every rank's ``Search.snapshot`` (rank order) as one search folder: ``path`` itself for one
    process, ``path/rank_<r>/`` for several (renamed into place together)."""
    if len(snapshots) == 1:
        Search.write(path, *snapshots[0])
        return
    with replace_folder(path) as tmp:
        for rank, snapshot in enumerate(snapshots):
            Search.write(tmp / f"rank_{rank}", *snapshot)


class Snapshots:
    """Saves the search to ``<run>/search`` every ``checkpoint_seconds`` of search time (as a
    ``Search.run`` callback) and on demand. All ranks save at the same ticks (the decision uses the
    all-reduced search time); rank 0 writes. ``count`` and ``seconds`` (wall time spent) say what it cost."""

    def __init__(self, run_dir: Path | None, config: PlannerConfig, run_id: str):
        self.run_dir, self.run_config, self.run_id = run_dir, config_dict(config), run_id
        self.interval = config.checkpoint_seconds
        self.next_at: float | None = None
        """Search seconds of the next snapshot; set from the first status (all-reduced, so every rank agrees)."""
        self.count, self.seconds = 0, 0.0
        self.ticks: int | None = None
        """Tick of the last snapshot written."""

    def __call__(self, search: Search, status: SearchStatus) -> None:
        if self.next_at is None:
            self.next_at = status.seconds + self.interval
        if not status.done and status.seconds >= self.next_at:
            self.save(search)
            self.next_at = status.seconds + self.interval

    def save(self, search: Search) -> None:
        start = time.perf_counter()
        tensors, meta = search.snapshot()
        meta = {**meta, "run_config": self.run_config, "run_id": self.run_id}
        snapshots = distributed.gather_objects((tensors.cpu(), meta))
        if self.run_dir is not None and snapshots is not None:
            write_search(self.run_dir / "search", snapshots)
        self.count += 1
        self.seconds += time.perf_counter() - start
        self.ticks = search.ticks


def interrupted_message(task: Task, run_dir: Path, ticks: int | None) -> str:
    """The one line printed when a run is stopped: where its search is and how to continue it."""
    if ticks is None:
        saved = current_folder(run_dir / "search")
        if saved is None:
            return "jacta-plan: interrupted before the first search snapshot; nothing to continue"
        ticks = read_search_meta(next(iter(saved.glob("rank_0")), saved)).get("ticks")
    world = distributed.world_size()
    launcher = ["torchrun", "--standalone", f"--nproc-per-node={world}", "-m", "jacta_warp.cli.plan"]
    command = shlex.join([*(launcher if world > 1 else ["jacta-plan"]), f"task={task.name}", f"resume={run_dir}"])
    return f"jacta-plan: interrupted; search saved at tick {ticks} in {run_dir / 'search'}; continue with: {command}"


@dataclasses.dataclass(frozen=True)
class PlanCommand:
    """A checked ``jacta-plan`` command line: the task loaded, the configuration validated, the flags read."""

    task: Task
    config: PlannerConfig
    out: str | None
    resume: str | None
    render: bool
    quiet: bool
    overwrite: bool


def parse_command(argv: list[str]) -> PlanCommand:
    """What ``jacta-plan argv`` asks for, without running it (a ``resume=`` folder's configuration is read, nothing
    is written); ``ConfigError`` or ``ValueError`` names a bad argument."""
    overrides = parse_overrides(argv, PATH_KEYS)
    task_name = overrides.pop("task", None)
    if not task_name:
        raise ConfigError("command line", "task", "missing: use jacta-plan task=<name> [key=value ...]")
    out = overrides.pop("out", None)
    resume = overrides.pop("resume", None)
    overwrite = pop_flag(overrides, "overwrite", False)
    render = pop_flag(overrides, "render", True)
    quiet = pop_flag(overrides, "quiet", False)
    saved = resume_config(Path(str(resume))) if resume else {}
    config = load_planner_config({**saved, **overrides})
    quiet_warp()
    return PlanCommand(load_task(str(task_name)), config, out, resume, render, quiet, overwrite)


def run(argv: list[str]) -> dict | None:
    """One planning run; returns the summary on rank 0 (None on other ranks, which write nothing)."""
    c = parse_command(argv)
    # rank 0 waits for the slowest shard: its whole time budget, plus demo extraction
    timeout = dt.timedelta(seconds=c.config.max_seconds) + distributed.DEFAULT_TIMEOUT
    with distributed.process_group(c.config.device, timeout) as device:
        return plan(c.task, c.config, device, argv, c.out, c.resume, c.render, c.quiet, c.overwrite)


def plan(
    task: Task,
    config: PlannerConfig,
    device: str,
    argv: list[str],
    out: str | None,
    resume: str | None,
    render: bool,
    quiet: bool,
    overwrite: bool = False,
) -> dict | None:
    """Rank r grows trees ``distributed.shard(n_trees)`` with seed ``seed + first tree index`` on
    ``device``, extracts their demos, and sends everything to rank 0, which writes the run folder."""
    world, main = distributed.world_size(), distributed.is_main()
    trees = distributed.shard(config.n_trees)
    local = dataclasses.replace(config, n_trees=len(trees), seed=config.seed + trees.start, device=device)
    stamp = dt.datetime.now(dt.UTC).strftime("%Y%m%d_%H%M%S")
    run_dir = Path(out or resume or f"runs/plan/{task.name}_{stamp}")
    in_place = resume is not None and same_folder(run_dir, resume)
    if resume:
        resume_folder(Path(resume))  # refuse a wrong process count before touching out=
    folder = open_on_main(
        lambda: RunFolder.open(run_dir, PLAN_RUN, overwrite=overwrite, resuming=in_place, task=task.name)
    )
    snapshots: Snapshots | None = None
    try:
        if main:
            on = f" on {world} processes" if world > 1 else ""
            backend = resolve_backend(config.backend, device)
            compiles = " (a model's first run compiles warp's kernels, ~1 min)" if backend == "warp" else ""
            print(f"jacta-plan: {task.name}: building {config.n_trees} trees{on}, {backend} backend{compiles}")
        setup_start = time.perf_counter()
        if resume:
            source = None if in_place else open_on_main(lambda: RunFolder.open_source(Path(resume), PLAN_RUN))
            with source or contextlib.nullcontext():  # locked and recovered: read this rank's search
                search = Search.load(resume_folder(Path(resume)), task, local)
        else:
            search = Search(task, local)
        setup_seconds = time.perf_counter() - setup_start
        keep = ("search",) if in_place else ()  # a continued run reads on from its search; all else is redone
        run_id = distributed.broadcast_object(folder.begin(argv, keep, task.name) if folder is not None else None)
        snapshots = Snapshots(run_dir if main else None, config, run_id)
        with StopRequest() as stop:  # all shards stop together, also on a stop request
            status = search.run(
                progress_bar=main and not quiet,
                callback=snapshots,
                combine=distributed.all_max,
                stop=lambda: stop.requested,
            )
        snapshots.save(search)  # the final search, before anything slower can be interrupted
        if status.interrupted:
            raise Interrupted(interrupted_message(task, run_dir, search.ticks) if main else "")
        check_nodes(*(distributed.all_sum(n) for n in search.node_counts()))  # on every rank, so all stop together
        shards = distributed.gather_objects(shard_report(task, search, status, trees, setup_seconds, snapshots))
        return write_run(task, config, argv, run_dir, render, shards, folder) if folder is not None else None
    except KeyboardInterrupt:
        ticks = snapshots.ticks if snapshots is not None else None
        raise Interrupted(interrupted_message(task, run_dir, ticks) if main else "") from None
    finally:
        if folder is not None:
            folder.close()


def shard_report(
    task: Task, search: Search, status: SearchStatus, trees: range, setup_seconds: float, snapshots: Snapshots
) -> dict:
    """What rank 0 needs of this rank's finished search (trees ``trees``): figures, demos, best path."""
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
    return {
        "trees": [trees.start, trees.stop],
        "seed": search.config.seed,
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
        "snapshots": {"count": snapshots.count, "seconds": snapshots.seconds},
        "demos": demo_part,
        "best_path_qpos": search.tree.data["qpos"][best, best_path].cpu().numpy(),
    }


def write_run(
    task: Task,
    config: PlannerConfig,
    argv: list[str],
    run_dir: Path,
    render: bool,
    shards: list[dict],
    folder: RunFolder,
) -> dict:
    """Rank 0: the run folder of all shards (``shard_report``'s dicts in rank order) beside the saved search,
    ``summary.json`` last (``folder.commit``); returns the summary."""
    world = len(shards)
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
        # search snapshots of this run (periodic and final) and the wall seconds they took, rank 0
        "snapshots": first["snapshots"],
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
    summary = folder.commit(summary)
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
