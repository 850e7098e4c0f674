"""Backend selection and the ``backend`` key of jacta-plan, jacta-train and JactaEnv."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch
from conftest import cached_task, run_python
from torchrl.envs.utils import check_env_specs

from jacta_rl.env import JactaEnv
from jacta_rl.train import TrainConfig
from jacta_warp.backends import CPU_DEFAULT, make_sim, resolve_backend
from jacta_warp.cli.plan import main as plan_main
from jacta_warp.config import ConfigError, parse
from jacta_warp.mujoco_sim import MujocoSim
from jacta_warp.planner.config import load_planner_config
from jacta_warp.planner.search import Search
from jacta_warp.sim import BatchedSim


def test_auto_takes_warp_on_cuda_and_the_measured_default_on_the_cpu() -> None:
    assert CPU_DEFAULT == "mujoco"
    assert resolve_backend("auto", "cpu") == "mujoco"
    assert resolve_backend("auto", "cuda:0") == "warp"
    assert resolve_backend("warp", "cpu") == "warp"
    assert isinstance(make_sim(cached_task("box_push_friction"), 2, "cpu"), MujocoSim)
    assert isinstance(make_sim(cached_task("box_push_friction"), 2, "cpu", "warp", max_action_steps=1), BatchedSim)


CPU_PLAN_SCRIPT = """
import sys
from jacta_warp.cli.plan import main
assert main(["task=box_push", "device=cpu", "n_trees=1", "batch_per_tree=2", "max_nodes=20", "capacity=20",
             "render=false", "quiet=true", "out=" + sys.argv[1]]) == 0
print(sorted(name for name in ("warp", "mujoco_warp", "jacta_warp.sim") if name in sys.modules))
"""


def test_a_cpu_plan_on_the_mujoco_backend_never_imports_warp(tmp_path: Path) -> None:
    """jacta-plan on the CPU (auto: mujoco) runs without importing warp or MuJoCo Warp, a third of the package's
    import time; ``jacta_warp.BatchedSim`` still resolves (on first use)."""
    script = CPU_PLAN_SCRIPT.replace("sys.argv[1]", repr(str(tmp_path / "run")))
    run = run_python(script, {"PYTHONPATH": str(Path(__file__).resolve().parents[1])})
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stdout.strip().splitlines()[-1] == "[]", run.stdout
    import jacta_warp

    assert jacta_warp.BatchedSim is BatchedSim


def test_unknown_or_impossible_backends_are_clear_errors() -> None:
    with pytest.raises(ValueError, match="backend must be one of warp, mujoco, auto"):
        resolve_backend("physx", "cpu")
    with pytest.raises(ValueError, match="backend=mujoco runs on the CPU"):
        resolve_backend("mujoco", "cuda:0")
    with pytest.raises(ConfigError, match=r"backend: expected one of \['warp', 'mujoco', 'auto'\]"):
        load_planner_config({"backend": "physx"})
    with pytest.raises(ConfigError, match="backend"):
        parse(TrainConfig, {"backend": "physx"}, "command line")


def test_a_search_continues_only_on_the_backend_that_saved_it(tmp_path: Path) -> None:
    config = {"device": "cpu", "n_trees": 2, "batch_per_tree": 4, "capacity": 200, "max_nodes": 200}
    task = cached_task("box_push_friction")
    search = Search(task, load_planner_config({**config, "backend": "warp"}))
    for _ in range(5):
        search.tick()
    assert search.sim.backend == "warp" and int(search.tree.count.min()) > 1
    search.save(tmp_path / "search")
    with pytest.raises(ValueError, match="grown on the warp simulator backend, this one is mujoco: continue it with"):
        Search.load(tmp_path / "search", task, load_planner_config({**config, "backend": "mujoco"}))
    resumed = Search.load(tmp_path / "search", task, load_planner_config({**config, "backend": "warp"}))
    assert resumed.sim.backend == "warp"


def test_jacta_plan_on_the_warp_backend_replays_its_demos_exactly(tmp_path: Path) -> None:
    out = tmp_path / "run"
    args = ["task=box_push_friction", "device=cpu", "backend=warp", "n_trees=2", "batch_per_tree=4", "max_nodes=60"]
    assert plan_main([*args, "capacity=60", "render=false", "quiet=true", f"out={out}"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["config"]["backend"] == "warp"
    assert summary["demos"]["count"] >= 1 and summary["demos"]["max_replay_error"] < 1e-5


def test_the_env_steps_the_same_physics_on_either_backend() -> None:
    envs = {b: JactaEnv("box_push_friction", num_envs=3, device="cpu", backend=b) for b in ("warp", "mujoco")}
    assert {b: env.sim.backend for b, env in envs.items()} == {"warp": "warp", "mujoco": "mujoco"}
    check_env_specs(envs["warp"])
    actions = torch.linspace(-1, 1, 12).reshape(4, 3, 1)
    observations = {}
    for backend, env in envs.items():
        td = env.reset()
        for action in actions:
            td = env.step(td.set("action", action))["next"]
        observations[backend] = td["observation"]
    torch.testing.assert_close(observations["warp"], observations["mujoco"], atol=1e-4, rtol=0)
