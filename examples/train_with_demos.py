"""A TorchRL-style DDPG script assembled from jacta-warp pieces, top to bottom.

    jacta-plan task=box_push out=runs/plan/bp
    python examples/train_with_demos.py --demos runs/plan/bp/demos --iterations 200

Online episodes come from TorchRL's own ``Collector`` over ``JactaEnv``; demonstrations come from
``PlannerCollector``. Both yield batches with the same keys, so either can be replaced by any other
collector that does (your own planner, a teleoperation log, a ``MultiSyncCollector`` ...): only
the two ``make_*_collector`` functions below would change.
"""

from __future__ import annotations

import argparse

import torch
from tensordict.nn import TensorDictSequential
from torchrl.collectors import Collector
from torchrl.data import LazyTensorStorage, ReplayBuffer
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import AdditiveGaussianModule, EGreedyModule
from torchrl.objectives import SoftUpdate

from jacta_rl.buffers import TRANSITION_KEYS
from jacta_rl.collectors import PlannerCollector
from jacta_rl.env import JactaEnv
from jacta_rl.loss import make_ddpg_loss, sync_target_normalizer
from jacta_rl.networks import make_actor_critic
from jacta_warp import Task, load_task
from jacta_warp.planner.demos import load_demos


def make_online_collector(env: JactaEnv, policy, episodes_per_batch: int) -> Collector:
    """Full episodes from TorchRL's Collector: [num_envs, horizon] per batch."""
    return Collector(env, policy, frames_per_batch=episodes_per_batch * env.task.horizon, total_frames=-1)


def make_demo_collector(demos: str, task: Task, episodes_per_batch: int) -> PlannerCollector:
    """Demonstrations checked against ``task`` (planned for it, finite, well masked) before any training."""
    return PlannerCollector(load_demos(demos, task), task.horizon, episodes_per_batch)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", default="box_push")
    parser.add_argument("--demos", required=True, help="a jacta-plan run's demos/ folder")
    parser.add_argument("--iterations", type=int, default=200)
    parser.add_argument("--online-episodes", type=int, default=3, help="online episodes per iteration")
    parser.add_argument("--demo-episodes", type=int, default=1, help="demo episodes per iteration (25%%)")
    parser.add_argument("--updates", type=int, default=40)
    parser.add_argument("--device", default="cpu")
    args = parser.parse_args()

    # environment, agent, loss
    task = load_task(args.task)
    env = JactaEnv(task, num_envs=args.online_episodes, device=args.device)
    eval_env = JactaEnv(task, num_envs=10, device=args.device, seed=1)
    actor, critic = make_actor_critic(task.nq + task.nv, task.nu)
    loss = make_ddpg_loss(actor, critic, gamma=0.98, horizon=task.horizon)
    target_updater = SoftUpdate(loss, tau=0.05)
    explore = TensorDictSequential(
        actor,
        AdditiveGaussianModule(env.action_spec, sigma_init=0.2, sigma_end=0.2),
        EGreedyModule(env.action_spec, eps_init=0.3, eps_end=0.3),
    )

    # data: two collectors feeding one replay buffer
    online = make_online_collector(env, explore, args.online_episodes)
    demos = make_demo_collector(args.demos, task, args.demo_episodes)
    buffer = ReplayBuffer(storage=LazyTensorStorage(1_000_000), batch_size=256)
    optimiser = torch.optim.Adam(loss.parameters(), lr=1e-3)
    normalizer = actor.module.normalizer

    # training loop
    for iteration, (online_batch, demo_batch) in enumerate(zip(online, demos, strict=False)):
        batch = torch.cat((online_batch.select(*TRANSITION_KEYS), demo_batch)).reshape(-1)
        normalizer.update(torch.cat((batch["observation"], batch["goal"]), -1))
        buffer.extend(batch)
        sync_target_normalizer(loss)  # target networks read inputs with the live statistics
        for _ in range(args.updates):
            losses = loss(buffer.sample())
            optimiser.zero_grad()
            (losses["loss_actor"] + losses["loss_value"]).backward()
            optimiser.step()
            target_updater.step()
        online.update_policy_weights_()
        if iteration % 20 == 19:
            with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
                rollout = eval_env.rollout(task.horizon, actor, break_when_any_done=False)
            success = rollout["next", "success"][:, -1].float().mean().item()
            print(
                f"iteration {iteration + 1}: eval success {success:.2f}, critic loss {losses['loss_value'].item():.4f}"
            )
        if iteration + 1 >= args.iterations:
            break
    online.shutdown()


if __name__ == "__main__":
    main()
