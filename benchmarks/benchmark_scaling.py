"""Scaling benchmark: throughput versus the number of parallel worlds, per simulator backend.

The sim, jacobian, planner, env and solution sections run every backend of ``--backends`` (default:
warp on CUDA; warp and mujoco on the CPU, side by side in one run, with the mujoco / warp ratio of
each configuration under ``backend_ratio``).

Sections (``--sections``, comma separated):
  sim       action steps/s and physics steps/s of ``Simulator.rollout`` versus nworld, next to the raw
            physics loop of the same length on the same worlds (the backend's ceiling: a graph-captured
            ``mujoco_warp.step`` loop, or one ``mujoco.rollout`` call), and the same action steps on
            plain MuJoCo with ``--baseline-threads`` threads. Also GPU memory per world.
  jacobian  exact action-step Jacobians/s (N·(1+nu) perturbation worlds in one rollout) versus N, next
            to the reference's node-by-node one-step ``mjd_transitionFD`` + Σ AᵏB approximation on the
            CPU, and that approximation's error against the exact float64 Jacobian.
  planner   node expansions/s of the batched search versus n_trees x batch_per_tree, the efficiency
            (physics steps/s inside the planner / raw mjw.step at the same worlds), and the per-node rate
            of the reference's sequential loop on plain MuJoCo; ``solution``: time to a solution (progress 1 - ε).
  env       JactaEnv frames/s versus num_envs, with the ratio to raw mjw.step.
  train     the learner (benchmarks/benchmark_learner.py, run as its own process): one DDPG update, one cycle's
            collection and one paper-recipe epoch per update mode (``--train-modes``), beside a plain PyTorch update
            of the same networks; its JSON is embedded under ``sections.train`` and its plot is <stem>_train.png.
  multi-gpu node expansions/s of the search versus the number of processes (1 .. all GPUs, one per
            GPU as ``torchrun`` runs jacta-plan), each running ``--multi-gpu-slots`` chains (weak
            scaling: a fixed load per GPU), all measured in this run; on the CPU, processes on the CPU.

Every timing is a median over ``--repeats`` synchronised runs after ``--warmup`` runs. Results go to
``<out>/scaling_<tag>_<date>.json`` (device, date, versions, command; the tag defaults to the
device type) and a PNG plot of the sim, jacobian and planner sections beside it.

    python benchmarks/benchmark_scaling.py --device cpu --quick          # minutes on a laptop CPU
    python benchmarks/benchmark_scaling.py --device cuda                 # 1 .. 65536 worlds on a GPU
    python benchmarks/benchmark_scaling.py --device cuda --sections multi-gpu --tasks planar_hand
"""

from __future__ import annotations

import argparse
import contextlib
import datetime as dt
import os
import shlex
import socket
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import matplotlib
import mujoco
import mujoco_warp as mjw
import numpy as np
import torch
import torch.multiprocessing as mp
import warp as wp
from mujoco import rollout as mj_rollout
from tensordict import TensorDict
from tqdm import tqdm

from jacta_warp import distributed
from jacta_warp.backends import make_sim, resolve_backend
from jacta_warp.cli import plan as plan_cli
from jacta_warp.files import read_json, save_figure, temporary, write_json
from jacta_warp.jacobian import control_jacobian, expand_for_jacobian, jacobian_from_rollout, worlds_per_node
from jacta_warp.mujoco_sim import MujocoSim
from jacta_warp.planner.config import PlannerConfig
from jacta_warp.planner.search import Search
from jacta_warp.provenance import device_name, versions
from jacta_warp.reference import chained_one_step_jacobian, foh_controls, one_step_transition
from jacta_warp.simulator import Simulator, resolve_device, start_state
from jacta_warp.task import Task, load_task

matplotlib.use("Agg")
import matplotlib.pyplot as plt

TASKS = ["box_push", "box_push_2d", "planar_hand", "floating_hand"]
ROBOT_TASKS = ["allegro_hand", "spot_box_grasp", "spot_ball_turn", "spot_stool_lift"]
GPU_NWORLDS = [1, 16, 256, 1024, 4096, 16384, 32768, 65536]
CPU_NWORLDS = [1, 4, 16, 64]
GPU_JACOBIAN_NODES = [1, 16, 256, 1024, 4096, 16384]
CPU_JACOBIAN_NODES = [1, 4, 16]
GPU_PLANNER_SLOTS = [8, 64, 512, 2048, 8192]
CPU_PLANNER_SLOTS = [8, 32]
GPU_MULTI_SLOTS = 4096
"""Chains per GPU in the multi-gpu section (8 trees x 512), where one GPU's planner rate saturates."""
CPU_MULTI_SLOTS = 8


def synchronize(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)
        wp.synchronize_device(str(device))


def median_seconds(fn: Callable[[], object], device: torch.device, repeats: int, warmup: int) -> float:
    """Median wall time of ``fn`` over ``repeats`` synchronised calls after ``warmup`` calls."""
    for _ in range(warmup):
        fn()
    synchronize(device)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        synchronize(device)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def random_actions(task: Task, n: int, device: torch.device, seed: int = 0) -> torch.Tensor:
    gen = torch.Generator().manual_seed(seed)
    return ((torch.rand(n, task.nu, generator=gen) * 2 - 1) * task.action_magnitude).to(device)


def sample_nodes(task: Task, n: int, n_actions: int = 4, seed: int = 0) -> TensorDict:
    """Search-like node states: the end of ``n_actions`` random actions from the start (float64 MuJoCo)."""
    sim = MujocoSim(task, n, dtype=torch.float64)
    state = start_state(task, n)
    for i in range(n_actions):
        out = sim.rollout(state, random_actions(task, n, torch.device("cpu"), seed=seed + i), 1)
        state = out.select("qpos", "qvel", "act", "setpoint")
    return state.float()


def gpu_memory_bytes(device: torch.device) -> int:
    if device.type != "cuda":
        return 0
    synchronize(device)
    return int(wp.get_mempool_used_mem_current(str(device))) + torch.cuda.memory_allocated(device)


# ----------------------------------------------------------------------------- sim section
def bench_sim_size(task: Task, nworld: int, device: torch.device, backend: str, repeats: int, warmup: int) -> dict:
    before = gpu_memory_bytes(device)
    sim = make_sim(task, nworld, device, backend)
    state = sim.default_state()
    action = random_actions(task, nworld, device)
    sim.rollout(state, action, 1, k_max=1)  # compiles and captures
    memory = gpu_memory_bytes(device) - before
    n_phys = task.physics_steps_per_action

    rollout_s = median_seconds(lambda: sim.rollout(state, action, 1, k_max=1), device, repeats, warmup)

    # Raw physics ceiling: the same number of physics steps on the same worlds.
    sim.set_state(state)
    raw_rate = raw_step_rate(sim, n_phys, device, repeats)
    return {
        "task": task.name,
        "backend": sim.backend,
        "nworld": nworld,
        "physics_steps_per_action": n_phys,
        "rollout_action_steps_per_s": nworld / rollout_s,
        "rollout_physics_steps_per_s": nworld * n_phys / rollout_s,
        "raw_physics_steps_per_s": raw_rate,
        "rollout_over_raw": nworld * n_phys / rollout_s / raw_rate,
        "memory_bytes_per_world": memory / nworld if device.type == "cuda" else None,
        "nconmax": getattr(sim, "nconmax", None),
        "njmax": getattr(sim, "njmax", None),
        "nthread": getattr(sim, "nthread", None),
    }


def bench_mujoco_baseline(task: Task, nbatch: int, nthread: int, repeats: int) -> dict:
    """Plain MuJoCo action steps (the mujoco backend) on ``nthread`` threads, float64."""
    sim = MujocoSim(task, nbatch, nthread=nthread, dtype=torch.float64)
    state = start_state(task, nbatch)
    action = random_actions(task, nbatch, torch.device("cpu"))
    seconds = median_seconds(lambda: sim.rollout(state, action, 1), torch.device("cpu"), repeats, 1)
    return {
        "task": task.name,
        "nbatch": nbatch,
        "nthread": nthread,
        "action_steps_per_s": nbatch / seconds,
        "action_steps_per_s_per_core": nbatch / seconds / max(nthread, 1),
        "physics_steps_per_s": nbatch * task.physics_steps_per_action / seconds,
    }


# ----------------------------------------------------------------------------- jacobian section
def bench_exact_jacobian(
    task: Task, n_nodes: int, centred: bool, device: torch.device, backend: str, repeats: int, warmup: int
) -> dict:
    p = worlds_per_node(task.nu, centred)
    sim = make_sim(task, n_nodes * p, device, backend)
    state = sample_nodes(task, n_nodes).to(device)
    action = random_actions(task, n_nodes, device)
    k = torch.ones(n_nodes, dtype=torch.int32, device=device)

    def jacobian() -> torch.Tensor:
        states, actions, ks = expand_for_jacobian(state, action, k, centred=centred)
        return jacobian_from_rollout(task, sim.rollout(states, actions, ks, k_max=1), task.nu, centred=centred)["B"]

    seconds = median_seconds(jacobian, device, repeats, warmup)
    return {
        "task": task.name,
        "backend": sim.backend,
        "scheme": "centred" if centred else "forward",
        "nodes": n_nodes,
        "worlds": n_nodes * p,
        "jacobians_per_s": n_nodes / seconds,
    }


def bench_reference_jacobian(task: Task, n_nodes: int, repeats: int) -> dict:
    """Node by node on one CPU thread: mjd_transitionFD at the node, then the chained Σ AᵏB."""
    d = mujoco.MjData(task.mj_model)
    states = sample_nodes(task, n_nodes)

    def all_nodes() -> None:
        for i in range(n_nodes):
            d.qpos[:] = states["qpos"][i].double().numpy()
            d.qvel[:] = states["qvel"][i].double().numpy()
            d.ctrl[task.actuators.numpy()] = states["setpoint"][i].double().numpy()
            a, b = one_step_transition(task, d, eps=1e-6, centred=False)
            chained_one_step_jacobian(task, a, b)

    seconds = median_seconds(all_nodes, torch.device("cpu"), repeats, 1)
    return {"task": task.name, "nodes": n_nodes, "jacobians_per_s": n_nodes / seconds}


def approximation_error(task: Task, n_nodes: int = 32, eps: float = 1e-4) -> dict:
    """Relative Frobenius error of the chained one-step Jacobian against the exact float64 one."""
    states = sample_nodes(task, n_nodes)
    action = random_actions(task, n_nodes, torch.device("cpu"), seed=100)
    exact_sim = MujocoSim(task, n_nodes * worlds_per_node(task.nu, False), dtype=torch.float64)
    k = torch.ones(n_nodes, dtype=torch.int32)
    exact = control_jacobian(exact_sim, states, action, k, eps=eps)["B"].numpy()
    s = [states[key].double().numpy() for key in ("qpos", "qvel", "setpoint")]
    d = mujoco.MjData(task.mj_model)
    errors = []
    for n in range(n_nodes):
        d.qpos[:], d.qvel[:] = s[0][n], s[1][n]
        d.ctrl[task.actuators.numpy()] = s[2][n]
        am, bm = one_step_transition(task, d, eps=1e-6, centred=True)
        approx = chained_one_step_jacobian(task, am, bm)[: 2 * task.nv]
        errors.append(np.linalg.norm(approx - exact[n]) / max(np.linalg.norm(exact[n]), 1e-12))
    return {
        "task": task.name,
        "nodes": n_nodes,
        "median_relative_error": float(np.median(errors)),
        "p90_relative_error": float(np.percentile(errors, 90)),
    }


# ----------------------------------------------------------------------------- planner section
def bench_planner(task: Task, slots: int, device: torch.device, backend: str, ticks: int, warmup: int) -> dict:
    """Node expansions/s of the batched search with ``slots`` = n_trees x batch_per_tree chains."""
    n_trees = min(8, slots)
    per_tree = slots // n_trees
    capacity = per_tree * (ticks + warmup) + 16
    config = PlannerConfig(
        n_trees=n_trees,
        batch_per_tree=per_tree,
        capacity=capacity,
        max_nodes=capacity,
        device=str(device),
        backend=backend,
    )
    search = Search(task, config)
    for _ in range(warmup):
        search.tick()
        search.status()
    synchronize(device)
    nodes_before = int(search.tree.count.sum())
    start = time.perf_counter()
    for _ in range(ticks):
        search.tick()
        search.status()  # one host sync per tick, as Search.run does
    synchronize(device)
    seconds = time.perf_counter() - start
    nodes = int(search.tree.count.sum()) - nodes_before
    worlds = search.sim.nworld
    n_phys = task.physics_steps_per_action
    raw = raw_step_rate(search.sim, n_phys, device)
    planner_phys = worlds * n_phys * ticks / seconds
    return {
        "task": task.name,
        "backend": search.sim.backend,
        "slots": slots,
        "n_trees": n_trees,
        "batch_per_tree": per_tree,
        "worlds": worlds,
        "node_expansions_per_s": nodes / seconds,
        "ticks_per_s": ticks / seconds,
        "planner_physics_steps_per_s": planner_phys,
        "raw_physics_steps_per_s": raw,
        "efficiency": planner_phys / raw,
    }


def raw_step_rate(sim: Simulator, n_phys: int, device: torch.device, repeats: int = 5) -> float:
    """Physics steps/s of n_phys plain physics steps on ``sim``'s worlds from their current state: a
    captured loop of ``mjw.step`` calls (warp), or one ``mujoco.rollout`` call on the simulator's threads
    holding the current setpoints (mujoco)."""
    if sim.backend == "mujoco":
        return raw_rollout_rate(sim, n_phys, repeats)
    with wp.ScopedDevice(str(device)):
        stream = wp.Stream(str(device)) if device.type == "cuda" else None
        with wp.ScopedStream(stream) if stream else contextlib.nullcontext():
            with wp.ScopedCapture(stream=stream) as capture:
                for _ in range(n_phys):
                    mjw.step(sim.model, sim.data)
        graph = capture.graph
        seconds = median_seconds(lambda: wp.capture_launch(graph, stream=stream), device, repeats, 1)
    return sim.nworld * n_phys / seconds


def raw_rollout_rate(sim: MujocoSim, n_phys: int, repeats: int) -> float:
    """Physics steps/s of one ``mujoco.rollout`` call of ``n_phys`` steps on the task's own model."""
    task, m = sim.task, sim.task.mj_model
    full = mujoco.mjtState.mjSTATE_FULLPHYSICS
    data = [mujoco.MjData(m) for _ in range(max(sim.nthread, 1))]
    template = np.zeros(mujoco.mj_stateSize(m, full))
    mujoco.mj_getState(m, data[0], template, full)
    state0 = np.tile(template, (sim.nworld, 1))
    state0[:, 1 : 1 + m.nq] = sim.qpos.double().numpy()  # FULLPHYSICS starts with time, then qpos, qvel
    state0[:, 1 + m.nq : 1 + m.nq + m.nv] = sim.qvel.double().numpy()
    ctrl = np.zeros((sim.nworld, 1, m.nu))
    ctrl[:, 0, task.actuators.numpy()] = sim.setpoint.double().numpy()
    with mj_rollout.Rollout(nthread=sim.nthread) as pool:

        def run() -> None:
            pool.rollout(m, data, state0, ctrl, nstep=n_phys)

        seconds = median_seconds(run, torch.device("cpu"), repeats, 1)
    return sim.nworld * n_phys / seconds


def bench_reference_search(task: Task, expansions: int = 100, seed: int = 0) -> dict:
    """Per-node cost of the reference's sequential loop on plain MuJoCo (one thread).

    Each expansion rolls out one action of k ~ U{1..3} base steps with ``mj_step`` and computes the
    new node's one-step ``mjd_transitionFD``; node selection and bookkeeping are left out, which
    favours the baseline.
    """
    m, d = task.mj_model, mujoco.MjData(task.mj_model)
    rng = np.random.default_rng(seed)
    nodes = sample_nodes(task, expansions)
    actions = random_actions(task, expansions, torch.device("cpu"), seed=seed).double().numpy()
    ks = rng.integers(1, 4, size=expansions)
    act_ids = task.actuators.numpy()

    def expand_all() -> None:
        for i in range(expansions):
            d.qpos[:], d.qvel[:] = nodes["qpos"][i].double().numpy(), nodes["qvel"][i].double().numpy()
            d.qacc_warmstart[:] = 0
            ctrl = foh_controls(
                task, d.qpos[None].copy(), nodes["setpoint"][i : i + 1].double().numpy(), actions[i : i + 1], int(ks[i])
            )[0]
            for u in ctrl:
                d.ctrl[:] = u
                mujoco.mj_step(m, d)
            d.ctrl[act_ids] = ctrl[-1][act_ids]
            one_step_transition(task, d, eps=1e-6, centred=False)

    seconds = median_seconds(expand_all, torch.device("cpu"), 3, 1)
    return {"task": task.name, "expansions": expansions, "node_expansions_per_s": expansions / seconds}


def time_to_solution(
    task: Task, device: torch.device, backend: str, n_trees: int, per_tree: int, max_seconds: float
) -> dict:
    """Search until every tree reaches a solution (progress 1 - ε of Eq. 1): setup (JIT, capture) and search
    time separately."""
    solved = plan_cli.solution_progress(task)
    start = time.perf_counter()
    config = PlannerConfig(
        n_trees=n_trees,
        batch_per_tree=per_tree,
        capacity=200_000,
        max_nodes=200_000,
        max_seconds=max_seconds,
        progress_threshold=solved,
        device=str(device),
        backend=backend,
    )
    search = Search(task, config)
    synchronize(device)
    setup = time.perf_counter() - start
    status = search.run(progress_bar=False)
    reached = plan_cli.time_to_solution(search.history, solved) or [None] * n_trees
    seconds = [r["seconds"] for r in reached if r is not None]
    return {
        "task": task.name,
        "backend": search.sim.backend,
        "n_trees": n_trees,
        "batch_per_tree": per_tree,
        "setup_seconds_including_jit": setup,
        "solution_progress": solved,
        "per_tree": reached,
        "median_seconds_to_solution": float(np.median(seconds)) if len(seconds) == n_trees else None,
        "final_progress": status.progress.tolist(),
    }


# ----------------------------------------------------------------------------- train section
def bench_train(args: argparse.Namespace, device: torch.device, plot_path: Path) -> dict:
    """benchmarks/benchmark_learner.py in its own process (its configurations are processes of their own): its
    report, whose plot is copied to ``plot_path``."""
    import shutil
    import subprocess
    import tempfile

    script = Path(__file__).with_name("benchmark_learner.py")
    with tempfile.TemporaryDirectory() as tmp:
        command = [sys.executable, str(script), f"--device={device.type}", f"--task={args.train_task}"]
        command += [f"--modes={args.train_modes}", f"--env-devices={args.train_env_devices}", f"--out={tmp}"]
        command += [f"--rounds={args.train_rounds}", f"--repeats={args.repeats}", "--tag=section"]
        command += [f"--cycles={args.train_cycles}"] if args.train_cycles else []
        command += [f"--baseline-tree={args.train_baseline_tree}"] if args.train_baseline_tree else []
        subprocess.run(command, check=True)
        report = read_json(next(Path(tmp).glob("learner_section_*.json")))
        staged = temporary(plot_path)  # beside the destination: the rename stays on one file system
        shutil.copyfile(next(Path(tmp).glob("learner_section_*.png")), staged)
        staged.replace(plot_path)
    return report


# ----------------------------------------------------------------------------- multi-gpu section
def _multi_gpu_rank(
    rank: int, world: int, port: int, task_name: str, device: str, slots: int, ticks: int, warmup: int, queue
) -> None:
    """One process of ``bench_multi_gpu`` (started as torchrun would): its own search on cuda:rank."""
    os.environ.update(MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port), WORLD_SIZE=str(world), RANK=str(rank))
    os.environ.update(LOCAL_RANK=str(rank), LOCAL_WORLD_SIZE=str(world))  # the mujoco backend shares the cores
    wp.config.quiet = True
    if device == "cpu":
        torch.set_num_threads(1)
    with distributed.process_group(device) as local:
        task = load_task(task_name)
        n_trees = min(8, slots)
        per_tree = slots // n_trees
        capacity = per_tree * (ticks + warmup) + 16
        config = PlannerConfig(
            n_trees=n_trees,
            batch_per_tree=per_tree,
            capacity=capacity,
            max_nodes=capacity,
            seed=rank * n_trees,  # as jacta-plan seeds a shard: seed + its first tree index
            device=local,
        )
        search = Search(task, config)
        dev = search.device
        for _ in range(warmup):
            search.tick()
            search.status()
        synchronize(dev)
        distributed.barrier()
        nodes_before = int(search.tree.count.sum())
        start = time.perf_counter()
        for _ in range(ticks):
            search.tick()
            search.status()
        synchronize(dev)
        own = time.perf_counter() - start
        distributed.barrier()  # the slowest process ends the measurement
        wall = time.perf_counter() - start
        row = {"device": str(dev), "nodes": int(search.tree.count.sum()) - nodes_before, "seconds": own}
        rows = distributed.gather_objects(row)
        if rows is not None:
            queue.put({"rows": rows, "wall_seconds": wall, "n_trees": n_trees, "batch_per_tree": per_tree})


def bench_multi_gpu(task: Task, processes: int, device: torch.device, slots: int, ticks: int, warmup: int) -> dict:
    """Node expansions/s of ``processes`` searches at once, one per GPU (or all on the CPU), each of
    ``slots`` chains; total nodes over the wall time from a common start to the slowest one's end."""
    ctx = mp.get_context("spawn")
    queue = ctx.SimpleQueue()
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    args = (processes, port, task.name, device.type, slots, ticks, warmup, queue)
    mp.start_processes(_multi_gpu_rank, args=args, nprocs=processes, join=True, start_method="spawn")
    out = queue.get()
    nodes = sum(r["nodes"] for r in out["rows"])
    return {
        "task": task.name,
        "processes": processes,
        "devices": [r["device"] for r in out["rows"]],
        "slots_per_process": slots,
        "n_trees_per_process": out["n_trees"],
        "batch_per_tree": out["batch_per_tree"],
        "ticks": ticks,
        "node_expansions_per_s": nodes / out["wall_seconds"],
        "per_process_node_expansions_per_s": [r["nodes"] / r["seconds"] for r in out["rows"]],
    }


# ----------------------------------------------------------------------------- env section
def bench_env(task: Task, num_envs: int, device: torch.device, backend: str, steps: int, warmup: int) -> dict:
    """JactaEnv frames/s (one frame = one 0.4 s env step of one world) with random actions, vs raw mjw.step."""
    from jacta_rl.env import JactaEnv

    env = JactaEnv(task, num_envs=num_envs, device=device, backend=backend)
    td = env.reset()

    def run(n: int) -> None:
        nonlocal td
        for _ in range(n):
            td["action"] = env.action_spec.rand()
            td = env.step_and_maybe_reset(td)[1]

    run(warmup)
    synchronize(device)
    start = time.perf_counter()
    run(steps)
    synchronize(device)
    seconds = time.perf_counter() - start
    n_phys = task.physics_steps_per_action
    raw = raw_step_rate(env.sim, n_phys, device)
    return {
        "task": task.name,
        "backend": env.sim.backend,
        "num_envs": num_envs,
        "frames_per_s": num_envs * steps / seconds,
        "physics_steps_per_s": num_envs * steps * n_phys / seconds,
        "raw_physics_steps_per_s": raw,
        "ratio_to_raw": num_envs * steps * n_phys / seconds / raw,
    }


# ----------------------------------------------------------------------------- driver
def backend_ratios(rows: list[dict], size: str | tuple[str, ...], metric: str) -> list[dict]:
    """``metric`` of the mujoco backend over warp's for every task and size (key or keys) both ran, in one run."""
    keys = (size,) if isinstance(size, str) else size
    by = {(r["task"], *(r[k] for k in keys), r["backend"]): r[metric] for r in rows}
    out = []
    for (task, *where, backend), value in by.items():
        warp = by.get((task, *where, "warp"))
        if backend == "mujoco" and warp:
            out.append(
                {
                    "task": task,
                    **dict(zip(keys, where, strict=True)),
                    "metric": metric,
                    "mujoco_over_warp": value / warp,
                }
            )
    return out


BACKEND_STYLE = {"warp": "-", "mujoco": "--"}
"""Line style of each backend in the plots."""


def plot(results: dict, path: Path) -> None:
    sections = [s for s in ("sim", "jacobian", "planner") if results["sections"].get(s)]
    if not sections:
        return
    fig, axes = plt.subplots(1, len(sections), figsize=(6.5 * len(sections), 4.5), squeeze=False)
    colors = dict(zip(TASKS + ROBOT_TASKS, plt.rcParams["axes.prop_cycle"].by_key()["color"], strict=False))
    styles = " and ".join(f"{b} ({'solid' if BACKEND_STYLE[b] == '-' else 'dashed'})" for b in results["backends"])
    for ax, section in zip(axes[0], sections, strict=True):
        data = results["sections"][section]
        for task in dict.fromkeys(r["task"] for r in data["rows"]):
            c = colors.get(task)
            for backend in results["backends"]:
                rows = [r for r in data["rows"] if r["task"] == task and r.get("backend", "warp") == backend]
                line = BACKEND_STYLE[backend]
                if section == "sim":
                    x = [r["nworld"] for r in rows]
                    y = [r["rollout_physics_steps_per_s"] for r in rows]
                    ax.plot(x, y, line + "o", color=c, label=f"{task} {backend}")
                    ax.plot(x, [r["raw_physics_steps_per_s"] for r in rows], line, color=c, alpha=0.35, linewidth=0.8)
                elif section == "planner":
                    x = [r["slots"] for r in rows]
                    ax.plot(
                        x, [r["node_expansions_per_s"] for r in rows], line + "o", color=c, label=f"{task} {backend}"
                    )
                else:
                    for scheme, marker, alpha in (("forward", "o", 1.0), ("centred", "s", 0.5)):
                        sub = [r for r in rows if r.get("scheme", "forward") == scheme]
                        x, y = [r["nodes"] for r in sub], [r["jacobians_per_s"] for r in sub]
                        ax.plot(x, y, line + marker, color=c, alpha=alpha, label=f"{task} {backend} {scheme}")
            if section == "sim":
                base = [b for b in data["mujoco_baseline"] if b["task"] == task]
                if base:
                    ax.axhline(base[0]["physics_steps_per_s"], color=c, linestyle=":", alpha=0.8)
            else:
                ref = [b for b in data["reference"] if b["task"] == task]
                key = "node_expansions_per_s" if section == "planner" else "jacobians_per_s"
                if ref:
                    ax.axhline(ref[0][key], color=c, linestyle=":", alpha=0.8)
        if section == "sim":
            ax.set_xlabel("worlds")
            ax.set_ylabel("physics steps / s")
            ax.set_title(f"rollout: {styles}; raw steps (thin); plain MuJoCo (dotted)", fontsize=9)
        elif section == "planner":
            ax.set_xlabel("parallel chains (n_trees x batch_per_tree)")
            ax.set_ylabel("node expansions / s")
            ax.set_title(f"batched search: {styles}; sequential plain MuJoCo (dotted)", fontsize=9)
        else:
            ax.set_xlabel("nodes")
            ax.set_ylabel("Jacobians / s")
            ax.set_title(f"action-step FD (o forward, s centred): {styles}; reference (dotted)", fontsize=9)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=6)
    fig.suptitle(f"{results['device_name']} - {results['date']}")
    fig.tight_layout()
    save_figure(fig, path)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument(
        "--sections",
        default="sim,jacobian",
        help="comma-separated: sim, jacobian, planner, solution, env, train, multi-gpu",
    )
    parser.add_argument(
        "--tasks",
        default=",".join(TASKS),
        help=f"comma-separated task names, or 'robot' ({', '.join(ROBOT_TASKS)}) or 'all' (both sets)",
    )
    parser.add_argument("--device", default="auto", help="cpu, cuda or auto")
    parser.add_argument(
        "--backends",
        default=None,
        help="comma-separated simulator backends (default: warp on cuda, warp,mujoco on cpu)",
    )
    parser.add_argument("--nworlds", default=None, help="comma-separated world counts (default per device)")
    parser.add_argument("--jacobian-nodes", default=None, help="comma-separated node counts (default per device)")
    parser.add_argument("--planner-slots", default=None, help="comma-separated n_trees x batch_per_tree totals")
    parser.add_argument("--planner-ticks", type=int, default=20, help="timed ticks per planner configuration")
    parser.add_argument("--env-steps", type=int, default=20, help="timed JactaEnv steps per configuration")
    parser.add_argument(
        "--multi-gpu-processes", default=None, help="comma-separated process counts (default 1 .. all GPUs; CPU 1,2)"
    )
    parser.add_argument("--multi-gpu-slots", type=int, default=None, help="n_trees x batch_per_tree per process")
    parser.add_argument("--solution-batch", type=int, default=None, help="chains per tree for time to solution")
    parser.add_argument("--solution-seconds", type=float, default=60.0, help="search budget per task, s")
    parser.add_argument("--train-task", default="box_push_friction", help="task of the train section")
    parser.add_argument("--train-modes", default="auto,eager,fused", help="update modes of the train section")
    parser.add_argument("--train-env-devices", default="auto", help="env_device values of the train section")
    parser.add_argument("--train-rounds", type=int, default=2, help="interleaved processes per train configuration")
    parser.add_argument("--train-cycles", type=int, default=None, help="cycles of its timed epoch (default 50)")
    parser.add_argument("--train-baseline-tree", default=None, help="a checkout to time at its defaults too")
    parser.add_argument("--baseline-threads", type=int, default=os.cpu_count(), help="threads of plain MuJoCo")
    parser.add_argument("--baseline-batch", type=int, default=256, help="states per plain-MuJoCo rollout call")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--warmup", type=int, default=2)
    parser.add_argument("--quick", action="store_true", help="small sizes and 3 repeats, for a CPU smoke run")
    parser.add_argument("--out", default="benchmarks/results", help="output folder")
    parser.add_argument("--tag", default=None, help="file name tag (default: device type)")
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> dict:
    args = parse_args(argv)
    wp.init()
    device = resolve_device(args.device)
    sections = [s.strip() for s in args.sections.split(",") if s.strip()]
    available = ("sim", "jacobian", "planner", "solution", "env", "train", "multi-gpu")
    unknown = set(sections) - set(available)
    if unknown:
        raise SystemExit(f"unknown sections {sorted(unknown)}; available: {', '.join(available)}")
    groups = {"robot": ROBOT_TASKS, "all": TASKS + ROBOT_TASKS}
    names = [n for name in args.tasks.split(",") if name.strip() for n in groups.get(name.strip(), [name.strip()])]
    tasks = [load_task(name) for name in names]
    gpu = device.type == "cuda"
    backends = list(dict.fromkeys(resolve_backend(b.strip(), device) for b in (args.backends or "").split(",") if b))
    backends = backends or (["warp"] if gpu else ["warp", "mujoco"])
    nworlds = [int(x) for x in args.nworlds.split(",")] if args.nworlds else (GPU_NWORLDS if gpu else CPU_NWORLDS)
    nodes = (
        [int(x) for x in args.jacobian_nodes.split(",")]
        if args.jacobian_nodes
        else (GPU_JACOBIAN_NODES if gpu else CPU_JACOBIAN_NODES)
    )
    repeats, warmup = (3, 1) if args.quick else (args.repeats, args.warmup)
    if args.quick and not args.nworlds:
        nworlds = [1, 16]
    if args.quick and not args.jacobian_nodes:
        nodes = [1, 4]
    now = dt.datetime.now(dt.UTC)
    results = {
        "device": str(device),
        "device_name": device_name(device),
        "date": now.isoformat(timespec="seconds"),
        "command": shlex.join([Path(sys.argv[0]).name, *(argv if argv is not None else sys.argv[1:])]),
        "cpu_count": os.cpu_count(),
        "backends": backends,
        "versions": versions(),
        "timing": f"median of {repeats} synchronised runs after {warmup} warm-up runs",
        "load_average_at_start": os.getloadavg(),  # 1, 5, 15 min: other processes sharing the CPU
        "sections": {},
    }
    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    stem = f"scaling_{args.tag or device.type}_{now.strftime('%Y%m%d')}"

    def save_partial(section: str, value: dict | list) -> None:
        """Write what a section has measured so far (marked incomplete), so a run cut off by a time limit keeps it;
        the section's complete entry replaces it."""
        results["sections"][section] = value
        results["incomplete_section"] = section
        write_json(out_dir / f"{stem}.json", results)

    if "sim" in sections:
        rows, baseline = [], []
        jobs = [(t, n, b) for t in tasks for n in nworlds for b in backends]
        for task, n, backend in tqdm(jobs, desc="sim", unit="config"):
            rows.append(bench_sim_size(task, n, device, backend, repeats, warmup))
            save_partial("sim", {"rows": rows})
        for task in tqdm(tasks, desc="plain MuJoCo", unit="task"):
            baseline.append(bench_mujoco_baseline(task, args.baseline_batch, args.baseline_threads, repeats))
        ratio = backend_ratios(rows, "nworld", "rollout_physics_steps_per_s")
        results["sections"]["sim"] = {"rows": rows, "mujoco_baseline": baseline, "backend_ratio": ratio}
        write_json(out_dir / f"{stem}.json", results)
    if "jacobian" in sections:
        rows = []
        jobs = [(t, n, c, b) for t in tasks for c in (False, True) for n in nodes for b in backends]
        for task, n, centred, backend in tqdm(jobs, desc="jacobian", unit="config"):
            rows.append(bench_exact_jacobian(task, n, centred, device, backend, repeats, warmup))
            save_partial("jacobian", {"rows": rows})
        reference = [bench_reference_jacobian(t, 16, repeats) for t in tasks]
        errors = [approximation_error(t) for t in tasks]
        results["sections"]["jacobian"] = {
            "rows": rows,
            "reference": reference,
            "approximation_error": errors,
            "backend_ratio": backend_ratios(rows, ("scheme", "nodes"), "jacobians_per_s"),
        }
        write_json(out_dir / f"{stem}.json", results)

    if "planner" in sections:
        slot_counts = (
            [int(x) for x in args.planner_slots.split(",")]
            if args.planner_slots
            else (GPU_PLANNER_SLOTS if gpu else CPU_PLANNER_SLOTS)
        )
        rows = []
        jobs = [(t, n, b) for n in slot_counts for t in tasks for b in backends]  # small sizes of every task first
        for task, n, backend in tqdm(jobs, desc="planner", unit="config"):
            rows.append(bench_planner(task, n, device, backend, ticks=args.planner_ticks, warmup=3))
            save_partial("planner", {"rows": rows})
        reference = [bench_reference_search(t) for t in tasks]
        ratio = backend_ratios(rows, "slots", "node_expansions_per_s")
        results["sections"]["planner"] = {"rows": rows, "reference": reference, "backend_ratio": ratio}
        write_json(out_dir / f"{stem}.json", results)
    if "env" in sections:
        jobs = [(t, n, b) for t in tasks for n in nworlds for b in backends]
        rows = []
        for task, n, backend in tqdm(jobs, desc="env", unit="config"):
            rows.append(bench_env(task, n, device, backend, steps=args.env_steps, warmup=3))
            save_partial("env", {"rows": rows})
        results["sections"]["env"] = {"rows": rows, "backend_ratio": backend_ratios(rows, "num_envs", "frames_per_s")}
        write_json(out_dir / f"{stem}.json", results)
    if "multi-gpu" in sections:
        counts = (
            [int(x) for x in args.multi_gpu_processes.split(",")]
            if args.multi_gpu_processes
            else (list(range(1, torch.cuda.device_count() + 1)) if gpu else [1, 2])
        )
        if gpu and max(counts) > torch.cuda.device_count():
            raise SystemExit(f"--multi-gpu-processes {max(counts)} > {torch.cuda.device_count()} visible GPUs")
        slots = args.multi_gpu_slots or (GPU_MULTI_SLOTS if gpu else CPU_MULTI_SLOTS)
        rows = []
        for task, n in tqdm([(t, n) for t in tasks for n in counts], desc="multi-gpu", unit="config"):
            rows.append(bench_multi_gpu(task, n, device, slots, ticks=args.planner_ticks, warmup=3))
        for r in rows:
            one = next((b for b in rows if b["task"] == r["task"] and b["processes"] == 1), None)
            r["speedup_over_1"] = r["node_expansions_per_s"] / one["node_expansions_per_s"] if one else None
        results["sections"]["multi-gpu"] = {"scaling": "weak: the same chains per process", "rows": rows}
        write_json(out_dir / f"{stem}.json", results)
    if "solution" in sections:
        per_tree = args.solution_batch or (512 if gpu else 8)
        jobs = [(t, b) for t in tasks for b in backends]
        rows = []
        for task, backend in tqdm(jobs, desc="solution", unit="config"):
            rows.append(time_to_solution(task, device, backend, 5, per_tree, args.solution_seconds))
            save_partial("solution", rows)
        results["sections"]["solution"] = rows
        write_json(out_dir / f"{stem}.json", results)
    if "train" in sections:
        results["sections"]["train"] = bench_train(args, device, out_dir / f"{stem}_train.png")
        write_json(out_dir / f"{stem}.json", results)
    results.pop("incomplete_section", None)
    results["load_average_at_end"] = os.getloadavg()
    write_json(out_dir / f"{stem}.json", results)
    plot(results, out_dir / f"{stem}.png")
    print_summary(results)
    print(f"wrote {out_dir / stem}.json and .png")
    return results


def print_summary(results: dict) -> None:
    for r in results["sections"].get("train", {}).get("rows", []):
        print(
            f"train {r['name']:<14} update {r['update_ms']:.2f} ms (plain {r['plain_update_ms']:.2f} ms), collection "
            f"{r['collect_ms']:.0f} ms, epoch {r['epoch_s']:.1f} s"
        )
    sim = results["sections"].get("sim")
    if sim:
        print(
            f"\n{'task':<14}{'backend':>8}{'nworld':>8}{'action/s':>12}{'phys/s':>12}{'raw/s':>12}{'ratio':>7}"
            f"{'B/world':>9}"
        )
        for r in sim["rows"]:
            mem = r["memory_bytes_per_world"]
            print(
                f"{r['task']:<14}{r.get('backend', 'warp'):>8}{r['nworld']:>8}{r['rollout_action_steps_per_s']:>12.3g}"
                f"{r['rollout_physics_steps_per_s']:>12.3g}{r['raw_physics_steps_per_s']:>12.3g}"
                f"{r['rollout_over_raw']:>7.2f}{(f'{mem:.0f}' if mem else '-'):>9}"
            )
        for b in sim["mujoco_baseline"]:
            print(
                f"plain MuJoCo {b['task']:<14} {b['nthread']} threads: {b['action_steps_per_s']:.3g} action/s "
                f"({b['action_steps_per_s_per_core']:.3g} per core)"
            )
    planner = results["sections"].get("planner")
    if planner:
        for r in planner["rows"]:
            print(
                f"planner {r['task']:<14} {r.get('backend', 'warp'):<7} slots={r['slots']:<6} worlds={r['worlds']:<7} "
                f"{r['node_expansions_per_s']:.3g} nodes/s  efficiency {r['efficiency']:.2f}"
            )
        for r in planner["reference"]:
            print(f"reference sequential search {r['task']:<14} {r['node_expansions_per_s']:.3g} nodes/s (1 thread)")
    for r in results["sections"].get("env", {}).get("rows", []):
        print(
            f"env {r['task']:<14} {r.get('backend', 'warp'):<7} num_envs={r['num_envs']:<7} "
            f"{r['frames_per_s']:.3g} frames/s ({r['ratio_to_raw']:.2f} of raw physics steps)"
        )
    for r in results["sections"].get("multi-gpu", {}).get("rows", []):
        speedup = r["speedup_over_1"]
        print(
            f"multi-gpu {r['task']:<14} processes={r['processes']:<3} slots/process={r['slots_per_process']:<6} "
            f"{r['node_expansions_per_s']:.3g} nodes/s" + (f"  x{speedup:.2f} of 1 process" if speedup else "")
        )
    for r in results["sections"].get("solution", []):
        median, setup = r["median_seconds_to_solution"], r["setup_seconds_including_jit"]
        print(f"time to solution {r['task']:<14} {r['backend']:<7} median {median} s (setup incl. JIT {setup:.1f} s)")
    for name, section in results["sections"].items():
        for r in section.get("backend_ratio", []) if isinstance(section, dict) else []:
            where = ", ".join(f"{k}={v}" for k, v in r.items() if k not in ("task", "metric", "mujoco_over_warp"))
            print(f"mujoco / warp {name:<9} {r['task']:<14} {where:<24} {r['mujoco_over_warp']:.2f}x ({r['metric']})")
    jac = results["sections"].get("jacobian")
    if jac:
        for r in jac["rows"]:
            print(
                f"jacobian {r['task']:<14} {r.get('backend', 'warp'):<7} {r['scheme']:<8} N={r['nodes']:<6} "
                f"{r['jacobians_per_s']:.3g} /s"
            )
        for r in jac["reference"]:
            print(f"reference one-step {r['task']:<14} {r['jacobians_per_s']:.3g} /s (1 thread)")
        for r in jac["approximation_error"]:
            print(f"Σ AᵏB approximation error {r['task']:<14} {r['median_relative_error']:.3g} (median relative)")


if __name__ == "__main__":
    main()
