"""load_policy: the trained actor back from a run folder, for deployment and for TorchRL rollouts."""

from __future__ import annotations

from pathlib import Path

import torch
from torchrl.collectors import Collector

from jacta_rl.env import JactaEnv
from jacta_rl.policy import load_policy
from jacta_rl.train import TrainConfig, Trainer

TINY = dict(epochs=0, cycles=1, rollouts=2, updates=1, batch_size=16, eval_episodes=1, device="cpu")


def test_a_loaded_policy_acts_in_torchrl_rollouts_and_collectors(tmp_path: Path) -> None:
    # the Policy is an (observation, goal) callable: env.rollout passed it every observation key (TypeError) and
    # Collector refused it; Policy.module is the TorchRL policy
    trainer = Trainer("box_push", TrainConfig(**TINY), tmp_path)
    trainer.save(tmp_path / "checkpoint.pt")
    policy = load_policy(tmp_path)
    env = JactaEnv(policy.metadata["task"], num_envs=2)
    with torch.no_grad():
        rollout = env.rollout(3, policy.module)
        expected = trainer.actor(rollout.select("observation", "goal"))["action"]
    torch.testing.assert_close(rollout["action"], expected)
    torch.testing.assert_close(rollout["action"], policy(rollout["observation"], rollout["goal"]))
    collector = Collector(env, policy.module, frames_per_batch=4, total_frames=4)
    try:
        assert next(iter(collector))["action"].shape == (2, 2, env.task.nu)
    finally:
        collector.shutdown()
