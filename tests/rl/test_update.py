"""DDPGUpdater: every update mode computes what TorchRL's DDPGLoss (eager) computes, from the same minibatches."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from jacta_rl.train import TrainConfig, Trainer
from jacta_rl.update import resolve_update_mode

TINY = dict(epochs=1, cycles=3, rollouts=2, updates=6, batch_size=32, eval_episodes=1, device="cpu")


def filled_trainer(tmp_path: Path, device: str, **config) -> Trainer:
    """A trainer whose buffer holds three cycles of episodes (the same ones for the same seed and device)."""
    trainer = Trainer("box_push_friction", TrainConfig(**{**TINY, "device": device, **config}), tmp_path)
    for _ in range(3):
        episodes = trainer.collect(0.0).reshape(-1)
        trainer.normalizer.update(torch.cat((episodes["observation"], episodes["goal"]), -1))
        trainer.buffer.extend(episodes)
    return trainer


def trained(trainer: Trainer, cycles: int = 3) -> tuple[list[dict], dict[str, torch.Tensor]]:
    """The mean losses of ``cycles`` cycles of updates and the loss module's weights after them."""
    losses = [trainer.update() for _ in range(cycles)]
    return losses, {key: value.detach().clone() for key, value in trainer.loss.state_dict().items()}


def assert_same_training(a: tuple[list[dict], dict], b: tuple[list[dict], dict], atol: float) -> None:
    for left, right in zip(a[0], b[0], strict=True):
        assert left == pytest.approx(right, rel=1e-4, abs=1e-6)
    for key, value in a[1].items():  # the loss module's state: weights, normaliser statistics, its gamma
        torch.testing.assert_close(
            b[1][key].to(value.device), value, atol=atol, rtol=1e-4, msg=lambda m, key=key: f"{key}: {m}"
        )


@pytest.mark.parametrize("action_l2", [1.0, 0.0])
def test_fused_updates_compute_what_the_torchrl_loss_computes(tmp_path: Path, action_l2: float) -> None:
    """Same seeds, same minibatches: the fused losses and weights follow TorchRL's DDPGLoss (with its action penalty,
    clipped TD(0) target and absorbing flag) within float tolerance over three cycles of Adam steps."""
    eager = trained(filled_trainer(tmp_path / "eager", "cpu", update_mode="eager", action_l2=action_l2))
    fused = trained(filled_trainer(tmp_path / "fused", "cpu", update_mode="fused", action_l2=action_l2))
    assert_same_training(eager, fused, atol=1e-5)
    before = filled_trainer(tmp_path / "untrained", "cpu").loss.state_dict()
    assert any(not torch.equal(before[k], v) for k, v in fused[1].items()), "the updates changed no weight"


def test_the_fused_update_reads_the_absorbing_flag_and_the_clipped_target(tmp_path: Path) -> None:
    """A batch whose every transition absorbs has target r: the fused and eager value losses agree on it, and
    differ from those of the same batch bootstrapping (so the flag is read, not ignored)."""
    results = {}
    for mode in ("eager", "fused"):
        trainer = filled_trainer(tmp_path / mode, "cpu", update_mode=mode)
        stored = trainer.buffer.storage[: len(trainer.buffer)]
        stored.set_(("next", "absorbing"), torch.ones_like(stored["next", "absorbing"]))
        absorbing = trainer.update()["loss_value"]
        stored.set_(("next", "absorbing"), torch.zeros_like(stored["next", "absorbing"]))
        results[mode] = (absorbing, trainer.update()["loss_value"])
    assert results["fused"] == pytest.approx(results["eager"], rel=1e-4)
    assert results["fused"][0] != pytest.approx(results["fused"][1], rel=1e-3)


def test_a_mode_resumed_from_a_checkpoint_of_another_mode_uses_its_own_optimiser(tmp_path: Path) -> None:
    """Loading Adam's state restores the saved run's kernel flags; the trainer sets its own mode's again."""
    eager = Trainer("box_push", TrainConfig(**TINY, update_mode="eager"), tmp_path / "eager")
    eager.train(progress_bar=False)
    fused = Trainer("box_push", TrainConfig(**{**TINY, "epochs": 2}, update_mode="fused"), tmp_path / "fused")
    fused.load(tmp_path / "eager" / "checkpoint.pt")
    assert all(group["fused"] for group in fused.actor_optim.param_groups + fused.critic_optim.param_groups)
    fused.train(progress_bar=False)
    assert fused.epoch == 2 and all(torch.isfinite(p).all() for p in fused.loss.parameters())


def test_update_modes_resolve_by_device_and_refuse_what_cannot_run() -> None:
    cpu, cuda = torch.device("cpu"), torch.device("cuda")
    assert resolve_update_mode("auto", cpu) == "fused"
    assert resolve_update_mode("auto", cuda) == "graph"
    assert resolve_update_mode("auto", cuda, data_parallel=True) == "fused"
    assert resolve_update_mode("eager", cuda) == "eager"
    with pytest.raises(ValueError, match="update_mode=graph captures a CUDA graph and needs device=cuda"):
        resolve_update_mode("graph", cpu)
    with pytest.raises(ValueError, match="cannot run under torchrun"):
        resolve_update_mode("graph", cuda, data_parallel=True)
    with pytest.raises(ValueError, match="update_mode must be one of auto, eager, fused, graph, got 'jit'"):
        resolve_update_mode("jit", cpu)
    with pytest.raises(ValueError, match="update_mode"):
        TrainConfig(update_mode="jit")


@pytest.mark.gpu
@pytest.mark.parametrize("mode", ["fused", "graph"])
def test_cuda_update_modes_compute_what_the_torchrl_loss_computes(tmp_path: Path, mode: str) -> None:
    """On CUDA, fused and the captured graph (a warm-up cycle, then a capture replayed every cycle) follow eager."""
    eager = trained(filled_trainer(tmp_path / "eager", "cuda", update_mode="eager"), cycles=4)
    other = trained(filled_trainer(tmp_path / mode, "cuda", update_mode=mode), cycles=4)
    assert_same_training(eager, other, atol=1e-4)


@pytest.mark.gpu
def test_a_captured_update_is_replayed_and_captured_again_after_a_load(tmp_path: Path) -> None:
    trainer = filled_trainer(tmp_path / "run", "cuda", update_mode="graph")
    trained(trainer, cycles=3)
    graph = trainer.ddpg._graph
    assert graph is not None
    trainer.save(tmp_path / "checkpoint.pt")
    trainer.load(tmp_path / "checkpoint.pt")
    assert trainer.ddpg._graph is None
    trained(trainer, cycles=3)
    assert trainer.ddpg._graph is not None and trainer.ddpg._graph is not graph
