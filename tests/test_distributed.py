"""Several processes of one host (gloo on the CPU): sharded planning and data-parallel training.

No ``from conftest import``: spawned ranks re-import this module, where another folder's conftest may come first.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest
import torch
import torch.multiprocessing as mp
from tensordict import TensorDict

from jacta_warp import distributed, load_task
from jacta_warp.cli import plan
from jacta_warp.files import load_tensordict
from jacta_warp.planner.config import load_planner_config
from jacta_warp.planner.demos import concat_demos, extract_demos, load_demos
from jacta_warp.planner.search import Search

TORCHRUN = Path(sys.executable).with_name("torchrun")
PLAN_CONFIG = {"device": "cpu", "batch_per_tree": 4, "max_nodes": 60, "capacity": 90}
PLAN = ["task=box_push_friction", "render=false", "quiet=true", *(f"{k}={v}" for k, v in PLAN_CONFIG.items())]
TRAIN = ["task=box_push_friction", "device=cpu", "epochs=1", "cycles=2", "rollouts=1", "updates=3", "batch_size=32"]
TRAIN += ["eval_episodes=1", "quiet=true"]


def torchrun(n: int, module: str, args: list[str]) -> None:
    """``torchrun --standalone --nproc-per-node n -m module args``; fails the test with its output."""
    cmd = [str(TORCHRUN), "--standalone", "--nproc-per-node", str(n), "-m", module, *args]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-4000:]


def assert_same(a: TensorDict, b: TensorDict) -> None:
    assert a.batch_size == b.batch_size and set(a.keys(True, True)) == set(b.keys(True, True))
    for key in a.keys(True, True):
        assert torch.equal(a[key], b[key]), key


@pytest.mark.parametrize("world", [1, 2, 3, 5])
def test_shards_cover_every_item_exactly_once(world: int) -> None:
    for n in range(world, 12):
        shards = [distributed.shard_range(n, r, world) for r in range(world)]
        assert [i for s in shards for i in s] == list(range(n))
        assert max(map(len, shards)) - min(map(len, shards)) <= 1
    if world > 1:
        with pytest.raises(ValueError, match="at least one each"):
            distributed.shard_range(world - 1, 0, world)


def test_one_process_helpers_are_identities() -> None:
    assert not distributed.active() and distributed.rank() == 0 and distributed.world_size() == 1
    assert distributed.shard(5) == range(5) and distributed.rank_seed(7) == 7
    assert distributed.local_device("auto") == "auto" and distributed.local_device("cuda:1") == "cuda:1"
    x = torch.arange(3)
    assert distributed.gather_objects(x) == [x] and distributed.broadcast_object(x) is x
    assert distributed.all_gather_cat(x) is x and distributed.all_sum(4) == 4


def test_two_process_plan_is_the_union_of_its_one_process_shards(tmp_path: Path) -> None:
    two = tmp_path / "two"
    torchrun(2, "jacta_warp.cli.plan", [*PLAN, "n_trees=3", f"out={two}"])
    summary = json.loads((two / "summary.json").read_text())
    assert summary["world_size"] == 2 and summary["config"]["n_trees"] == 3
    assert [s["trees"] for s in summary["shards"]] == [[0, 2], [2, 3]]  # every tree once
    assert [s["seed"] for s in summary["shards"]] == [0, 2]  # seed + index of the shard's first tree
    assert sorted(p.name for p in two.iterdir()) == ["demos", "progress.png", "run.json", "search", "summary.json"]
    assert sorted(p.name for p in (two / "search").iterdir()) == ["rank_0", "rank_1"]

    # each rank's shard is exactly the one-process search of its trees and seed, ticked as often
    task = load_task("box_push_friction")
    searches = []
    for rank, (n_trees, seed) in enumerate(((2, 0), (1, 2))):
        search = Search(task, load_planner_config({**PLAN_CONFIG, "n_trees": n_trees, "seed": seed}))
        for _ in range(summary["ticks"]):
            search.tick()
        tensors, _ = search.snapshot()
        for part in ("tree", "state", "sim"):  # nodes, search and random state, in-flight worlds
            assert_same(load_tensordict(two / "search" / f"rank_{rank}" / part), tensors[part])
        searches.append(search)
    assert summary["nodes"] == [n for s in searches for n in s.tree.count.tolist()]
    assert summary["progress"] == [p for s in searches for p in s.progress().tolist()]
    assert summary["stop_reason"] == "node budget" and max(summary["nodes"]) >= 60  # one tree full stops all
    # rank 0's demos are the union of the shards' demos, in tree order
    demos = load_demos(two / "demos")
    assert demos.batch_size[0] == summary["demos"]["count"] == 3
    union = [extract_demos(task, s.tree, plan.demo_targets(s), task.spec.success_threshold)[0] for s in searches]
    assert_same(demos, concat_demos(union))

    # a run of two processes continues with two, and only with two
    assert plan.main([*PLAN, "n_trees=3", f"resume={two}", f"out={tmp_path / 'x'}"]) == 2
    more = tmp_path / "more"
    # (no progress threshold: box_push_friction trees may all reach 0.99 before the raised budget)
    raised = ["max_nodes=90", "progress_threshold=1.0"]
    torchrun(2, "jacta_warp.cli.plan", [*PLAN, "n_trees=3", *raised, f"resume={two}", f"out={more}"])
    resumed = json.loads((more / "summary.json").read_text())
    assert resumed["ticks"] > summary["ticks"] and max(resumed["nodes"]) >= 90


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _train_rank(rank: int, port: int, root: str) -> None:
    """One of two ranks of ``jacta-train``, as torchrun would start it; saves what the test compares."""
    env = {"MASTER_ADDR": "127.0.0.1", "MASTER_PORT": str(port), "WORLD_SIZE": "2", "RANK": str(rank)}
    os.environ.update(env, LOCAL_RANK=str(rank))
    torch.set_num_threads(1)
    from jacta_rl.cli import run

    trainer = run([*TRAIN, f"out={root}/run_{rank}"])
    result = {
        "state": trainer.loss.state_dict(),
        "observations": trainer.buffer[:]["observation"],
        "env_steps": trainer.env_steps,
        "horizon": trainer.task.horizon,
    }
    torch.save(result, Path(root) / f"rank_{rank}.pt")


def test_data_parallel_training_keeps_ranks_identical(tmp_path: Path) -> None:
    mp.spawn(_train_rank, args=(free_port(), str(tmp_path)), nprocs=2, join=True)
    r0, r1 = (torch.load(tmp_path / f"rank_{r}.pt", weights_only=False) for r in range(2))
    assert not torch.equal(r0["observations"], r1["observations"])  # each rank explores on its own
    assert r0["state"].keys() == r1["state"].keys()
    for key, value in r0["state"].items():
        assert torch.equal(value, r1["state"][key]), key  # networks, targets and normaliser
    steps = 2 * 2 * 1 * r0["horizon"]  # ranks x cycles x rollouts x horizon
    assert r0["env_steps"] == r1["env_steps"] == steps
    # saw both ranks' data: a state and a goal per transition
    assert int(r0["state"]["actor_network_params.module.normalizer.count"]) == 2 * steps
    checkpoint = torch.load(tmp_path / "run_0" / "checkpoint.pt", weights_only=False)
    for key, value in checkpoint["target"].items():
        assert torch.equal(value, r0["state"][key]), key
    assert (tmp_path / "run_0" / "metrics.csv").is_file() and not (tmp_path / "run_1").exists()
