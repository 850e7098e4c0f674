"""Trainer: a short run stays finite and lowers the critic loss; checkpoints round-trip; bad input is refused."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch
from tensordict.nn import TensorDictModule

from jacta_rl.cli import main
from jacta_rl.env import is_success
from jacta_rl.train import TrainConfig, Trainer, run_summary

TINY = dict(epochs=1, cycles=3, rollouts=2, updates=10, batch_size=64, eval_episodes=2, device="cpu")


def test_short_run_is_finite_and_lowers_the_critic_loss(tmp_path: Path) -> None:
    # γ = 0 makes the TD target the reward itself, so the critic loss on a fixed batch must fall
    # (with bootstrapping the moving target networks can raise it early in training)
    trainer = Trainer("box_push_friction", TrainConfig(**{**TINY, "gamma": 0.0}), tmp_path)
    episodes = trainer.collect(0.0).reshape(-1)
    trainer.normalizer.update(torch.cat((episodes["observation"], episodes["goal"]), -1))
    trainer.buffer.extend(episodes)
    fixed = trainer.buffer.sample()
    before = float(trainer.loss(fixed)["loss_value"].detach())
    for _ in range(8):
        trainer.update()
    after = trainer.loss(fixed)
    assert torch.isfinite(after["loss_value"]) and torch.isfinite(after["loss_actor"])
    assert float(after["loss_value"].detach()) < before


@pytest.mark.parametrize("absorbing", [True, False])
def test_success_stops_bootstrapping_only_when_absorbing(tmp_path: Path, absorbing: bool) -> None:
    trainer = Trainer("box_push_friction", TrainConfig(**{**TINY, "absorbing_success": absorbing}), tmp_path)
    batch = trainer.collect(0.0).reshape(-1)[:8]
    expected = batch["next", "terminated"] | (is_success(batch["next", "reward"]) if absorbing else False)
    assert torch.equal(batch["next", "absorbing"], expected)
    batch["next", "reward"][:4] = 0.0  # pretend the first four transitions reached the goal (Eq. 1)
    success = is_success(batch["next", "reward"])
    batch["next", "absorbing"] = batch["next", "terminated"] | (success if absorbing else False)
    with torch.no_grad():
        trainer.critic.module.mlp[-1].bias.fill_(-10.0)  # a pessimistic critic: bootstrapping shows
        target = trainer.loss.value_estimator.value_estimate(batch.clone())
    if absorbing:
        assert torch.equal(target[:4], torch.zeros_like(target[:4]))
    else:
        assert (target[:4] < -1.0).all()
    assert (target[4:] < -1.0).all()


def test_checkpoint_round_trip_and_resume(tmp_path: Path) -> None:
    trainer = Trainer("box_push_friction", TrainConfig(**TINY), tmp_path / "a")
    trainer.train(progress_bar=False)
    assert (tmp_path / "a" / "metrics.csv").read_text().count("\n") == 2
    assert list((tmp_path / "a" / "tensorboard").glob("events.out.tfevents.*"))
    restored = Trainer("box_push_friction", TrainConfig(**TINY), tmp_path / "b")
    restored.load(tmp_path / "a" / "checkpoint.pt")
    batch = trainer.buffer.sample()[:8]
    torch.testing.assert_close(restored.actor(batch.clone())["action"], trainer.actor(batch.clone())["action"])
    torch.testing.assert_close(restored.normalizer.mean, trainer.normalizer.mean)
    assert restored.epoch == 1 and restored.env_steps == trainer.env_steps
    assert trainer.history[-1]["demo_transitions"] == 0, "reported in every metrics row (no demos here)"
    state = torch.load(tmp_path / "a" / "checkpoint.pt", weights_only=True)
    assert state["task"]["robot_joints"] == ["pusher_x"] and state["task"]["action_time_step"] == pytest.approx(0.4)


def test_evaluation_reports_success_and_final_distance_ratio(tmp_path: Path) -> None:
    from tensordict.nn import TensorDictModule

    trainer = Trainer("box_push_friction", TrainConfig(**TINY), tmp_path / "a")
    trainer.acting = TensorDictModule(
        lambda obs, goal: torch.zeros(obs.shape[0], 1), ["observation", "goal"], ["action"]
    )
    assert trainer.evaluate() == (0.0, pytest.approx(1.0))  # a still pusher leaves the box where it started
    trainer.train(progress_bar=False)
    assert 0.0 <= trainer.history[-1]["eval_distance_ratio"] == pytest.approx(1.0)
    assert trainer.history[-1]["success_rate_nominal"] == 0.0
    assert trainer.history[-1]["eval_env_steps"] == (2 + 2 + 1) * trainer.task.horizon, "2 + 2 perturbed, 1 nominal"


def test_evaluation_starts_are_a_stated_distribution_and_the_nominal_start(tmp_path: Path) -> None:
    config = TrainConfig(**{**TINY, "eval_episodes": 6, "eval_robot_noise": 0.03, "eval_object_noise": 0.02})
    trainer = Trainer("box_push_friction", config, tmp_path)  # one start state: evaluation perturbs it
    starts = trainer.eval_env.reset()["observation"]
    nominal = torch.cat((trainer.task.start_qpos, trainer.task.start_qvel))
    assert starts[:, 0].unique().numel() == 6 and starts[:, 1].unique().numel() == 6, "episodes differ"
    assert (starts[:, 0] - nominal[0]).abs().max() <= 0.03 + 1e-6 and (starts[:, 1] - nominal[1]).abs().max() <= 0.02
    nominal_starts = trainer.eval_env_nominal.reset()["observation"]
    torch.testing.assert_close(nominal_starts, nominal.expand_as(nominal_starts))
    trainer.evaluate()
    trainer.eval_env.rewind()
    torch.testing.assert_close(trainer.eval_env.reset()["observation"], starts, msg="the same draws every epoch")


def test_a_task_start_distribution_replaces_the_evaluation_perturbations(tmp_path: Path) -> None:
    config = TrainConfig(**{**TINY, "eval_episodes": 64, "eval_robot_noise": 0.03, "eval_object_noise": 0.02})
    trainer = Trainer("box_push", config, tmp_path)
    task = trainer.task
    starts = trainer.eval_env.reset()["observation"][:, : task.nq]
    assert ((starts >= task.start_lower) & (starts <= task.start_upper)).all()
    assert (starts.amax(0) - starts.amin(0) > 0.8).all(), "the task's box, not ±0.03 around its start"
    assert torch.equal(starts, task.sample_starts(64, torch.Generator().manual_seed(config.seed + 1))[0])
    nominal = trainer.eval_env_nominal.reset()["observation"]
    assert torch.equal(nominal, torch.cat((task.start_qpos, task.start_qvel)).expand_as(nominal))


def test_invalid_steps_never_enter_the_replay_buffer(tmp_path: Path) -> None:
    from tensordict.nn import TensorDictModule

    config = TrainConfig(**{**TINY, "cycles": 1, "random_action_probability": 0.0, "noise_std": 0.0})
    trainer = Trainer("box_push", config, tmp_path)

    def nan_in_world_0(observation: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        action = torch.zeros(observation.shape[0], 1)
        action[0] = float("nan")
        return action

    trainer.explore = TensorDictModule(nan_in_world_0, ["observation", "goal"], ["action"])
    trainer.train(progress_bar=False)
    stored = trainer.buffer[:]
    assert len(trainer.buffer) == trainer.task.horizon, "world 0's steps were all invalid"
    assert not stored["next", "invalid"].any() and stored["action"].isfinite().all()
    assert trainer.env_steps == 2 * trainer.task.horizon, "the invalid steps were simulated all the same"


def test_bad_checkpoints_are_refused(tmp_path: Path) -> None:
    trainer = Trainer("box_push_friction", TrainConfig(**TINY), tmp_path / "a")
    (tmp_path / "garbage.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="cannot read checkpoint"):
        trainer.load(tmp_path / "garbage.pt")
    trainer.save(tmp_path / "a" / "checkpoint.pt")
    other = Trainer("box_push_2d_friction", TrainConfig(**TINY), tmp_path / "b")
    with pytest.raises(ValueError, match="trained on task 'box_push_friction'"):
        other.load(tmp_path / "a" / "checkpoint.pt")


def test_jacta_train_cli(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    args = [f"{k}={v}" for k, v in TINY.items()]
    assert main(["task=box_push_friction", *args, "quiet=true", f"out={tmp_path}"]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert len(summary["history"]) == 1
    assert (tmp_path / "learning_curve.png").stat().st_size > 0
    assert main(["task=box_push_friction", "epochz=3"]) == 2
    assert "epochz: unknown key" in capsys.readouterr().err


def test_demo_episodes_enter_the_buffer_at_the_scheduled_ratio(tmp_path: Path) -> None:
    from conftest import box_push_demos

    from jacta_warp.planner.demos import save_demos

    task, demos = box_push_demos()
    save_demos(demos, tmp_path / "demos", task)
    config = TrainConfig(**{**TINY, "demos": str(tmp_path / "demos"), "demo_ratio": 0.5})
    trainer = Trainer("box_push_friction", config, tmp_path / "run")
    batch = trainer.collect(success_rate=0.0)
    assert batch.batch_size[0] == 2
    assert batch["next", "reward"][0].max() == 0.0, "the first episode is a demonstration that reaches the goal"
    from jacta_rl.train import planner_cost

    assert planner_cost(config.demos) is None, "not in a jacta-plan run folder"
    (tmp_path / "summary.json").write_text(json.dumps({"nodes": [300, 280], "search_seconds": 4.5}))
    assert planner_cost(config.demos) == {"planner_run": str(tmp_path), "nodes": 580, "seconds": 4.5}
    horizon = trainer.task.horizon
    assert (trainer.env_steps, trainer.demo_steps) == (2 * horizon, horizon), "both simulated episodes count"
    assert trainer.mixer.waiting_episodes == 1
    trainer.collect(success_rate=0.0)  # the waiting episode serves the next cycle: nothing more is simulated
    assert (trainer.env_steps, trainer.demo_steps) == (2 * horizon, 2 * horizon)


def test_real_demo_transitions_are_counted_beside_the_padded_demo_steps(tmp_path: Path) -> None:
    # demo_steps counts horizon steps per demo episode, padding included: a 25 % demo share of short demos was
    # about 5 % real demo transitions, and no count said so
    from conftest import box_push_demos

    from jacta_warp.planner.demos import save_demos

    task, demos = box_push_demos()
    one = demos[:1]  # every demo episode is this demo
    save_demos(one, tmp_path / "demos", task)
    length = int(one["mask"].sum())
    config = TrainConfig(**{**TINY, "demos": str(tmp_path / "demos"), "demo_ratio": 0.5})
    trainer = Trainer("box_push_friction", config, tmp_path / "run")
    trainer.collect(success_rate=0.0)
    trainer.collect(success_rate=0.0)
    assert (trainer.demo_steps, trainer.demo_transitions) == (2 * task.horizon, 2 * length)
    assert length < task.horizon
    trainer.save(tmp_path / "saved.pt")
    restored = Trainer("box_push_friction", config, tmp_path / "restored")
    restored.load(tmp_path / "saved.pt")
    assert restored.demo_transitions == 2 * length


@pytest.mark.filterwarnings("error::UserWarning")  # no library warning about re-initialised targets
def test_imitation_baseline_pretrains_and_acts_with_the_better_policy(tmp_path: Path) -> None:
    from conftest import box_push_demos

    from jacta_rl.pretrain import BetterOfTwo
    from jacta_warp.planner.demos import save_demos

    task, demos = box_push_demos()
    save_demos(demos, tmp_path / "demos", task)
    config = TrainConfig(**{**TINY, "demos": str(tmp_path / "demos"), "imitation_steps": 50})
    trainer = Trainer("box_push_friction", config, tmp_path / "run")
    assert isinstance(trainer.acting.module, BetterOfTwo)
    # π_IL alone, as it stands before the first epoch (RL leaves π_IL's weights alone, but the shared input
    # normaliser moves with the online data): what train() records as imitation_only
    actor_il = TensorDictModule(trainer.actor_il, in_keys=["observation", "goal"], out_keys=["action"])
    before = trainer.evaluate(policy=actor_il)
    trainer.train(progress_bar=False)
    state = torch.load(tmp_path / "run" / "checkpoint.pt", weights_only=True)
    assert state["actor_il"] is not None
    alone = trainer.imitation_only
    assert alone is not None and (alone["success_rate"], alone["eval_distance_ratio"]) == before
    assert state["imitation_only"] == alone and run_summary(trainer)["imitation_only"] == alone
    assert alone["loss_imitation"] > 0 and alone["loss_value"] > 0
    resumed = Trainer("box_push_friction", config, tmp_path / "run")
    resumed.load(tmp_path / "run" / "checkpoint.pt")
    assert resumed.imitation_only == alone
    with pytest.raises(ValueError, match="needs demos"):
        Trainer("box_push_friction", TrainConfig(**{**TINY, "imitation_steps": 5}), tmp_path / "other")


@pytest.mark.parametrize("pretrain_critic", [True, False])
def test_pretrain_critic_false_fits_pi_il_alone(pretrain_critic: bool, tmp_path: Path) -> None:
    from conftest import box_push_demos

    from jacta_warp.planner.demos import save_demos

    task, demos = box_push_demos()
    save_demos(demos, tmp_path / "demos", task)
    plain = Trainer("box_push_friction", TrainConfig(**TINY), tmp_path / "plain")
    keys = {**TINY, "demos": str(tmp_path / "demos"), "imitation_steps": 20, "pretrain_critic": pretrain_critic}
    trainer = Trainer("box_push_friction", TrainConfig(**keys), tmp_path / "run")
    critic, untrained = trainer.critic.state_dict(), plain.critic.state_dict()
    same = all(torch.equal(critic[k], untrained[k]) for k in untrained if "normalizer" not in k)
    assert same is not pretrain_critic  # the same initial weights (one seed); only setting (2) fits them
    assert (trainer.pretrain_losses["loss_value"] == 0.0) is not pretrain_critic


def test_a_task_goal_distribution_gives_every_nominal_episode_its_own_goal(tmp_path: Path) -> None:
    trainer = Trainer("box_push", TrainConfig(**{**TINY, "eval_episodes": 4}), tmp_path)
    if trainer.task.goal_lower is None:
        pytest.skip("box_push has no goal distribution")
    goals = trainer.eval_env_nominal.reset()["goal"]
    assert goals.shape[0] == 4 and goals.unique(dim=0).shape[0] == 4


def test_a_planner_summary_of_the_wrong_types_gives_no_planner_cost(tmp_path: Path) -> None:
    """A summary.json beside demos/ whose search_seconds was "lots" (or NaN) went into the training summary as is."""
    from jacta_rl.train import planner_cost

    demos = str(tmp_path / "demos")
    for corrupt in ('{"nodes": [1, 2], "search_seconds": "lots"}', '{"nodes": [3], "search_seconds": NaN}'):
        (tmp_path / "summary.json").write_text(corrupt)
        assert planner_cost(demos) is None
    for corrupt in ({"nodes": [1.5], "search_seconds": 1}, {"nodes": 3, "search_seconds": 1}, [1], {"nodes": [1]}):
        (tmp_path / "summary.json").write_text(json.dumps(corrupt))
        assert planner_cost(demos) is None
    (tmp_path / "summary.json").write_text(json.dumps({"nodes": [300, 280], "search_seconds": 4.5}))
    assert planner_cost(demos) == {"planner_run": str(tmp_path), "nodes": 580, "seconds": 4.5}
