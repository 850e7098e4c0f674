"""Shared fixtures: tasks and simulators are built once per session (kernel compilation is the slow part)."""

from __future__ import annotations

import dataclasses
import functools
import os
import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np
import pytest
import torch
import warp as wp
import yaml
from tensordict import TensorDict

from jacta_warp.cli.plan import demo_targets
from jacta_warp.mujoco_sim import MujocoSim
from jacta_warp.planner.config import load_planner_config
from jacta_warp.planner.demos import extract_demos
from jacta_warp.planner.search import Search
from jacta_warp.reference import foh_controls
from jacta_warp.sim import BatchedSim
from jacta_warp.simulator import Simulator
from jacta_warp.task import Task, envs_dir, load_task

wp.config.quiet = True

PLANAR_TASKS = ["box_push", "box_push_2d", "planar_hand", "floating_hand"]
"""The paper's four planar tasks."""
VARIANT_TASKS = ["box_push_friction", "box_push_2d_friction", "planar_hand_flip", "floating_hand_quarter_turn"]
"""Our harder variants of them: the simulator-agreement scenarios (contact without impacts) are written for
these. The paper's hands, as the reference models them, rest each proximal link on its knuckle sphere at
distance exactly 0 in every pose, so whether that contact is active follows rounding, and float32 against
float64 (or two warm starts) need not agree."""
BACKENDS = ["warp", "mujoco"]
"""Parametrisation for tests of the simulator interface: both backends must pass them."""


WITHOUT_SPOT_EXTRA = """
import importlib.abc, sys
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ("bosdyn", "grpc"):
            raise ModuleNotFoundError(f"No module named {name!r}")
sys.meta_path.insert(0, Block())
"""
"""Source for ``run_python`` to start with: bosdyn (the ``spot`` extra) and grpc cannot be imported after it, as on a
machine without the extra."""


def run_python(code: str, env: dict[str, str] | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    """Runs ``code`` in a fresh interpreter (this one's, with ``env`` over this process's environment).

    For what one process cannot show: thread counts other tests' threads would blur, module imports a test
    must block, log lines printed once per process. Returns the finished process, output captured as text.
    """
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout, env={**os.environ, **(env or {})}
    )


@functools.cache
def cached_task(name: str) -> Task:
    return load_task(name)


@functools.cache
def cached_sim(name: str, nworld: int, device: str = "cpu", backend: str = "warp") -> Simulator:
    if backend == "mujoco":
        return MujocoSim(cached_task(name), nworld, device)
    return BatchedSim(cached_task(name), nworld, device)


def box_push_demos() -> tuple[Task, TensorDict]:
    """box_push_friction and the demos [2, T] of a small CPU search (2 trees x 4 chains, 300 nodes)."""
    task = cached_task("box_push_friction")
    search = Search(
        task,
        load_planner_config({"device": "cpu", "n_trees": 2, "batch_per_tree": 4, "capacity": 300, "max_nodes": 300}),
    )
    search.run(progress_bar=False)
    demos, _ = extract_demos(task, search.tree, demo_targets(search), task.spec.success_threshold)
    return task, demos


def edited_task_copy(
    name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> Callable[[Callable[[dict], object]], None]:
    """Copy task ``name`` to ``tmp_path / "copy"`` (loadable as task ``copy``): the returned ``write(edit)`` writes
    its task.yaml with ``edit(spec)`` applied."""
    folder = tmp_path / "copy"
    shutil.copytree(envs_dir() / name, folder)
    monkeypatch.setenv("JACTA_ENVS", str(tmp_path))

    def write(edit: Callable[[dict], object]) -> None:
        spec = yaml.safe_load((folder / "task.yaml").read_text())
        edit(spec)
        (folder / "task.yaml").write_text(yaml.safe_dump(spec))

    return write


@functools.cache
def task_with_multi_step(name: str, multi_step: str) -> Task:
    """``name`` with ``action.multi_step`` set to ``multi_step`` (``ramp`` or ``retarget``)."""
    task = cached_task(name)
    action = dataclasses.replace(task.spec.action, multi_step=multi_step)
    return dataclasses.replace(task, spec=dataclasses.replace(task.spec, action=action))


def retargeting_task(name: str) -> Task:
    """``name`` with ``action.multi_step: retarget`` (every base step re-aims at the current position)."""
    return task_with_multi_step(name, "retarget")


@functools.cache
def reference_sim(name: str, nworld: int) -> MujocoSim:
    """The float64 mujoco backend: the reference the warp backend is held to."""
    return MujocoSim(cached_task(name), nworld, dtype=torch.float64)


def plain_mujoco_rollout(task: Task, state: TensorDict, action: torch.Tensor, k: torch.Tensor) -> dict[str, np.ndarray]:
    """Float64 ``mj_step`` in a Python loop, one world and one physics step at a time: the independent
    oracle of the mujoco backend. A ``retarget`` task (``action.multi_step``) runs each base step as a
    one-step action from the state it starts in. Returns the end ``qpos`` [n, nq], ``qvel`` [n, nv], ``sensor``
    [n, n_sensors] and ``steps_qpos`` [n, max k, nq] (the state after each base step; zeros past k)."""
    m, d = task.mj_model, mujoco.MjData(task.mj_model)
    s = {key: state[key].double().numpy() for key in ("qpos", "qvel", "act", "setpoint")}
    a, n, per_step = action.double().numpy(), action.shape[0], task.physics_steps_per_action
    out = {
        "qpos": np.zeros((n, m.nq)),
        "qvel": np.zeros((n, m.nv)),
        "sensor": np.zeros((n, task.n_sensors)),
        "steps_qpos": np.zeros((n, int(k.max()), m.nq)),
    }
    for w in range(n):
        mujoco.mj_resetData(m, d)
        d.qpos[:], d.qvel[:], d.act[:] = s["qpos"][w], s["qvel"][w], s["act"][w]
        kw, setpoint = int(k[w]), s["setpoint"][w : w + 1]
        segments = [kw] if task.spec.action.multi_step == "ramp" else [1] * kw
        done = 0
        for steps in segments:
            controls = foh_controls(task, d.qpos[None].copy(), setpoint, a[w : w + 1], steps)[0]
            setpoint = controls[-1:, task.actuators.numpy()]
            for u in controls:
                d.ctrl[:] = u
                mujoco.mj_step(m, d)
                done += 1
                if done % per_step == 0:
                    out["steps_qpos"][w, done // per_step - 1] = d.qpos
        mujoco.mj_kinematics(m, d)
        out["qpos"][w], out["qvel"][w] = d.qpos, d.qvel
        for j, (robot, obj) in enumerate(task.sensor_sites.tolist()):
            out["sensor"][w, j] = np.linalg.norm(d.site_xpos[robot] - d.site_xpos[obj])
    return out


DEVICES = ["cpu", pytest.param("cuda", marks=pytest.mark.gpu)]
"""Parametrisation for tests that must hold on both devices: the GPU computes what the CPU computes."""


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if torch.cuda.is_available():
        return
    skip = pytest.mark.skip(reason="needs a CUDA device")
    for item in items:
        if "gpu" in item.keywords:
            item.add_marker(skip)


@pytest.fixture(autouse=True)
def _seed() -> None:
    torch.manual_seed(0)


@pytest.fixture
def ctrl_c():
    """SIGINT raises KeyboardInterrupt, as in a terminal, also when the tests run as a background job
    (which starts with SIGINT ignored)."""
    import signal

    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)
