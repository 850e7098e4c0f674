"""The mujoco backend: against a plain mj_step loop, MuJoCo's own instability resets, threads, its model."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import mujoco
import numpy as np
import pytest
import torch
from conftest import (
    PLANAR_TASKS,
    cached_sim,
    cached_task,
    plain_mujoco_rollout,
    reference_sim,
    run_python,
    task_with_multi_step,
)
from test_sim import NWORLD, scenario

from jacta_warp.mujoco_sim import MujocoSim, sensing_model
from jacta_warp.simulator import start_state
from jacta_warp.task import load_task

# The mujoco backend starts every base step from a zero solver warm start, a plain mj_step loop
# carries it over: measured differences after three base steps are below 1e-9 on these tasks.
LOOP_TOL = 1e-7


@pytest.mark.parametrize("name", PLANAR_TASKS)
def test_rollout_matches_a_plain_mj_step_loop(name: str) -> None:
    """The paper's tasks under the ramp law, whose loop computes every control exactly as the backend does:
    their hands' knuckle contacts sit at distance exactly 0, so the last-bit rounding of the retarget law's
    equivalent control formulas (backend and loop) can flip them; the retarget law is checked against the
    loop on the variants (test_sim_retarget.py) and holds to 1e-12 on these when the formulas match."""
    task = task_with_multi_step(name, "ramp")
    state, action, k = scenario(name, NWORLD)
    out = MujocoSim(task, NWORLD, dtype=torch.float64).rollout(state, action, k)
    loop = plain_mujoco_rollout(task, state, action, k)
    assert out["qpos"].dtype == torch.float64 and out["valid"].all()
    np.testing.assert_allclose(out["qpos"].numpy(), loop["qpos"], atol=LOOP_TOL, rtol=0)
    np.testing.assert_allclose(out["qvel"].numpy(), loop["qvel"], atol=10 * LOOP_TOL, rtol=0)
    np.testing.assert_allclose(out["sensor"].numpy(), loop["sensor"], atol=LOOP_TOL, rtol=0)


def test_a_world_mujoco_resets_is_flagged_not_accepted(tmp_path: Path, monkeypatch, capfd) -> None:
    """qvel beyond mjMAXVAL: mj_checkVel resets the world to qpos0 (finite, inside the sanity bounds) and
    warns; the world must come back invalid at its start state, silently, the others untouched."""
    monkeypatch.chdir(tmp_path)  # MuJoCo's default warning handler would write MUJOCO_LOG.TXT here
    handler = mujoco.get_mju_user_warning()
    sim = reference_sim("planar_hand_flip", NWORLD)
    state, action, k = scenario("planar_hand_flip", NWORLD)
    clean = sim.rollout(state, action, k)
    bad = 4
    state["qvel"][bad, 5] = 1e11
    out = sim.rollout(state, action, k, record_steps=True)
    assert out["valid"].tolist() == [w != bad for w in range(NWORLD)]
    assert not out["steps"]["valid"][bad, : int(k[bad])].any()
    torch.testing.assert_close(out["qpos"][bad], state["qpos"][bad].double())  # its start state, not qpos0
    others = torch.arange(NWORLD) != bad
    assert torch.equal(out["qpos"][others], clean["qpos"][others])
    assert "WARNING" not in capfd.readouterr().out and not list(tmp_path.iterdir())
    assert mujoco.get_mju_user_warning() is handler


THREAD_COUNT_SCRIPT = """
import time
from pathlib import Path
from test_sim import NWORLD, scenario
from jacta_warp.mujoco_sim import MujocoSim
from jacta_warp.task import load_task

def threads():
    return len(list(Path("/proc/self/task").iterdir()))

task = load_task("box_push_2d_friction")
before = threads()
pooled = MujocoSim(task, NWORLD, nthread=3)
assert threads() - before == 3, threads() - before
inline = MujocoSim(task, NWORLD, nthread=0)
assert threads() - before == 3, threads() - before  # nthread 0 steps on the calling thread
state, action, k = scenario("box_push_2d_friction", NWORLD)
assert (pooled.rollout(state, action, k) == inline.rollout(state, action, k)).all()
del pooled  # the pool joins its threads; the kernel drops their /proc entries a moment later
deadline = time.monotonic() + 5.0
while threads() != before and time.monotonic() < deadline:
    time.sleep(0.01)
assert threads() == before, threads() - before
"""


def test_thread_count_is_honoured() -> None:
    """In a fresh interpreter: threads other tests leave behind (gRPC's, a deploy run's) come and go in this one."""
    paths = [str(Path(__file__).parent), *filter(None, [os.environ.get("PYTHONPATH")])]
    no_torch_pool = {"OMP_NUM_THREADS": "1"}  # a lazily started torch pool would count as the simulator's
    run = run_python(THREAD_COUNT_SCRIPT, {"PYTHONPATH": os.pathsep.join(paths), **no_torch_pool})
    assert run.returncode == 0, run.stderr


FORK_SCRIPT = """
import gc, os, signal, time
import torch
from test_sim import NWORLD, scenario
from jacta_warp.mujoco_sim import MujocoSim
from jacta_warp.task import load_task

task = load_task("box_push_2d_friction")
state, action, k = scenario("box_push_2d_friction", NWORLD)
live = MujocoSim(task, NWORLD, nthread=2)
expected = live.rollout(state, action, k)["qpos"]
dropped = MujocoSim(task, NWORLD, nthread=2)
dropped.rollout(state, action, k)
dropped.cycle = dropped  # garbage the parent has not collected yet
del dropped
pid = os.fork()
if pid == 0:  # the child collects the parent's garbage, then steps on the inherited simulator
    gc.collect()
    same = torch.equal(live.rollout(state, action, k)["qpos"], expected)
    os._exit(0 if same else 3)
deadline = time.monotonic() + 60.0
while time.monotonic() < deadline:
    done, status = os.waitpid(pid, os.WNOHANG)
    if done:
        break
    time.sleep(0.05)
else:
    os.kill(pid, signal.SIGKILL)
    raise SystemExit("the forked child hung")
assert os.waitstatus_to_exitcode(status) == 0, os.waitstatus_to_exitcode(status)
"""


def test_a_forked_child_collects_and_uses_inherited_simulators() -> None:
    """A ``fork`` ParallelEnv worker inherits the parent's simulators, live and garbage: their rollout pools'
    threads are not in the child, where destroying a pool hung (CI: segfaults in the workers)."""
    paths = [str(Path(__file__).parent), *filter(None, [os.environ.get("PYTHONPATH")])]
    run = run_python(FORK_SCRIPT, {"PYTHONPATH": os.pathsep.join(paths), "OMP_NUM_THREADS": "1"})
    assert run.returncode == 0, run.stderr


def test_model_is_the_tasks_plus_sensors() -> None:
    task = cached_task("planar_hand_flip")
    model = sensing_model(task)
    sites = set(task.sensor_sites.flatten().tolist())
    assert model.nsensordata == task.mj_model.nsensordata + 3 * len(sites) + 1
    assert (model.nq, model.nv, model.nu, model.ngeom) == (task.nq, task.nv, task.nu, task.mj_model.ngeom)
    assert model.opt.timestep == task.mj_model.opt.timestep


def test_a_model_file_changed_after_loading_is_an_error(tmp_path: Path, monkeypatch) -> None:
    shutil.copytree(load_task("box_push_friction").folder, tmp_path / "box_push_copy")
    monkeypatch.setenv("JACTA_ENVS", str(tmp_path))
    task = load_task("box_push_copy")
    scene = tmp_path / "box_push_copy" / task.spec.model
    scene.write_text(scene.read_text().replace('kp="400"', 'kp="300"'))
    with pytest.raises(ValueError, match="no longer compiles"):
        MujocoSim(task, 2)


def test_penetration_agrees_with_the_warp_backend() -> None:
    task = cached_task("box_push_2d_friction")
    n = 32
    lower, upper = torch.tensor([0.9, -0.1, 0.9, -0.1]), torch.tensor([1.1, 0.1, 1.3, 0.1])  # pusher near the box
    qpos = lower + torch.rand(n, task.nq) * (upper - lower)
    warp = cached_sim("box_push_2d_friction", n).penetration(qpos)
    sim = cached_sim("box_push_2d_friction", n, backend="mujoco")
    before = sim.get_state()
    depth = sim.penetration(qpos)
    assert depth.dtype == torch.float32 and (depth >= 0).all()
    assert (depth > 1e-3).sum() >= 4 and (depth == 0).sum() >= 4, "some candidates penetrate, some do not"
    torch.testing.assert_close(depth, warp, atol=1e-5, rtol=0)
    assert (sim.get_state() == before).all(), "the worlds' own state is untouched"


def test_the_cpu_only_backend_refuses_cuda_and_bad_arguments() -> None:
    task = cached_task("box_push_friction")
    with pytest.raises(ValueError, match="runs on the CPU"):
        MujocoSim(task, 2, "cuda:0")
    with pytest.raises(ValueError, match="nthread"):
        MujocoSim(task, 2, nthread=-1)
    with pytest.raises(ValueError, match="dtype"):
        MujocoSim(task, 2, dtype=torch.float16)


def test_outputs_are_float32_by_default_and_inputs_any_float() -> None:
    sim = cached_sim("box_push_friction", 2, backend="mujoco")
    state = start_state(cached_task("box_push_friction"), 2).apply(lambda x: x.double())
    out = sim.rollout(state, torch.zeros(2, 1, dtype=torch.float64), 1, record_steps=True)
    assert out["qpos"].dtype == out["sensor"].dtype == out["steps"]["qpos"].dtype == torch.float32
    assert sim.qpos.dtype == sim.get_state()["qvel"].dtype == torch.float32
