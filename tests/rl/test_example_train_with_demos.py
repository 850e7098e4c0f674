"""examples/train_with_demos.py, the stock-TorchRL script, runs at a small budget with finite losses; the
replay-buffer transforms it imports drop invalid rows, mark absorbing success and update the normaliser."""

from __future__ import annotations

import importlib.util
import math
import warnings
from pathlib import Path

import torch
from conftest import box_push_demos
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from jacta_rl import threads
from jacta_rl.env import JactaEnv
from jacta_rl.networks import RunningNormalizer
from jacta_rl.transforms import replay_transform
from jacta_warp.planner.demos import save_demos

EXAMPLE = Path(__file__).parents[2] / "examples" / "train_with_demos.py"


def load_example():
    spec = importlib.util.spec_from_file_location("train_with_demos", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_stock_torchrl_example_runs_with_finite_losses(tmp_path: Path, monkeypatch) -> None:
    task, demos = box_push_demos()
    save_demos(demos, tmp_path / "demos", task)
    monkeypatch.setattr(threads, "_state", {"chosen": False, "warned": False})  # as in a fresh process
    before = torch.get_num_threads()
    try:
        torch.set_num_threads(2)
        args = [
            "--task",
            task.name,
            "--demos",
            str(tmp_path / "demos"),
            "--iterations",
            "2",
            "--updates",
            "3",
            "--batch-size",
            "32",
        ]
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            result = load_example().main([*args, "--eval-every", "1", "--eval-episodes", "2"])
        assert torch.get_num_threads() == 1, "one torch thread on the CPU by default"
        assert not [w for w in caught if "intra-op threads" in str(w.message)], "threads set before env and loss"
    finally:
        torch.set_num_threads(before)
    assert set(result) == {"loss_actor", "loss_value", "success", "success_nominal"}
    assert all(math.isfinite(v) for v in result.values())


def test_the_replay_transform_drops_invalid_rows_marks_success_and_normalises() -> None:
    env = JactaEnv("box_push", num_envs=2, device="cpu")
    td = env.reset()
    batch = env.step(td.set("action", torch.tensor([[float("nan")], [0.5]])))
    batch["next", "reward"][1] = 0.0  # Eq. 1: world 1 reached its goal
    normalizer = RunningNormalizer(env.task.nq + env.task.nv, groups=2)
    buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(10), batch_size=4, transform=replay_transform(normalizer))
    buffer.extend(batch)
    assert len(buffer) == 1, "the NaN-action step is no transition"
    assert bool(buffer[:]["next", "absorbing"].all()), "success is absorbing"
    assert int(normalizer.count) == 2, "one observation and one goal"
    assert bool(buffer.sample()["next", "absorbing"].all())
