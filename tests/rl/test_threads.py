"""Torch threads: one on the CPU by default (the fast setting next to the simulator), recorded in every metrics row;
a stock script on a multi-threaded CPU torch is told once."""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest
import torch

from jacta_rl import threads
from jacta_rl.threads import resolve_torch_threads, set_torch_threads


@pytest.fixture
def restore_threads():
    before = torch.get_num_threads()
    yield
    torch.set_num_threads(before)


def test_automatic_threads_are_one_on_the_cpu_and_torchs_on_cuda(restore_threads) -> None:
    assert resolve_torch_threads(0, "cpu") == 1
    assert resolve_torch_threads(3, "cpu") == 3
    torch.set_num_threads(2)
    assert resolve_torch_threads(0, "cuda") == 2
    with pytest.raises(ValueError, match="torch_threads must be >= 0"):
        resolve_torch_threads(-1, "cpu")
    assert set_torch_threads(0, "cpu") == 1 == torch.get_num_threads()


def test_the_trainer_sets_and_records_its_threads(tmp_path: Path, restore_threads) -> None:
    from jacta_rl.train import TrainConfig, Trainer, run_summary

    torch.set_num_threads(2)
    config = TrainConfig(epochs=1, cycles=1, rollouts=1, updates=1, batch_size=8, eval_episodes=1, device="cpu")
    trainer = Trainer("box_push", config, tmp_path)
    assert torch.get_num_threads() == 1 and trainer.torch_threads == 1
    trainer.train(progress_bar=False)
    assert trainer.history[-1]["torch_threads"] == 1 and run_summary(trainer)["torch_threads"] == 1
    Trainer("box_push", TrainConfig(**{**config.__dict__, "torch_threads": 2}), tmp_path / "b")
    assert torch.get_num_threads() == 2


@pytest.fixture
def fresh_thread_state(monkeypatch, restore_threads):
    """Torch at 2 CPU threads in a process where no count was set through set_torch_threads and none warned."""
    monkeypatch.setattr(threads, "_state", {"chosen": False, "warned": False})
    torch.set_num_threads(2)


def many_threads_warnings(build) -> list[str]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        build()
    return [str(w.message) for w in caught if "intra-op threads" in str(w.message)]


def test_a_stock_script_on_a_multithreaded_cpu_torch_is_told_once(fresh_thread_state) -> None:
    # a stock script's DDPG update ran 7-9x slower at torch's default threads on 2 cores, and nothing said so
    from jacta_rl.env import JactaEnv
    from jacta_rl.loss import make_ddpg_loss
    from jacta_rl.networks import make_actor_critic

    (message,) = many_threads_warnings(lambda: JactaEnv("box_push", 1))
    assert "torch runs 2 intra-op threads" in message and "jacta_rl.threads.set_torch_threads(0, 'cpu')" in message
    actor, critic = make_actor_critic(4, 1, hidden=8, depth=1)
    assert many_threads_warnings(lambda: make_ddpg_loss(actor, critic, 0.98, 10)) == [], "once per process"
    threads._state["warned"] = False
    assert len(many_threads_warnings(lambda: make_ddpg_loss(actor, critic, 0.98, 10))) == 1, "the loss warns too"
    threads._state["warned"] = False
    torch.set_num_threads(1)
    assert many_threads_warnings(lambda: JactaEnv("box_push", 1)) == [], "one thread: nothing to say"


def test_the_entry_points_set_their_threads_and_do_not_warn(fresh_thread_state, tmp_path: Path) -> None:
    from jacta_rl.train import TrainConfig, Trainer

    config = TrainConfig(epochs=1, cycles=1, rollouts=1, updates=1, batch_size=8, eval_episodes=1, device="cpu")
    assert many_threads_warnings(lambda: Trainer("box_push", config, tmp_path)) == []
    torch.set_num_threads(2)
    chosen = TrainConfig(**{**config.__dict__, "torch_threads": 2})  # two threads, chosen: no warning either
    assert many_threads_warnings(lambda: Trainer("box_push", chosen, tmp_path / "b")) == []
