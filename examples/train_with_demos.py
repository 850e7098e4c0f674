"""DDPG with planner demonstrations as a stock TorchRL script: Collector, DDPGLoss, SoftUpdate, replay buffer.

    jacta-plan task=box_push_friction out=runs/plan/bp
    python examples/train_with_demos.py --demos runs/plan/bp/demos --iterations 1000

Online episodes come from TorchRL's own ``Collector`` over ``JactaEnv``; demonstrations from
``PlannerCollector``. Both yield batches with the same keys, so either can be replaced by any other
collector that does (your own planner, a teleoperation log, a ``MultiSyncCollector`` ...). What the
recipe adds to TorchRL's DDPG is imported as TorchRL pieces: the buffer transform
``jacta_rl.transforms.replay_transform`` (drops invalid steps, marks success as absorbing for the loss,
updates the input normaliser actor and critic share), the loss ``make_ddpg_loss`` (``DDPGLoss`` with the
squared-action penalty and the clipped TD(0) target) and ``SoftUpdate`` stepped once per iteration
(one cycle of ``--updates`` updates). ``--device cuda`` moves env, networks, collectors and buffer;
torch runs on one CPU thread by default (``--torch-threads``, ``jacta_rl.threads``).
"""

from __future__ import annotations

import argparse

import torch
from tensordict.nn import TensorDictSequential
from torchrl.collectors import Collector
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import AdditiveGaussianModule, EGreedyModule
from torchrl.objectives import SoftUpdate

from jacta_rl.collectors import PlannerCollector
from jacta_rl.env import JactaEnv, is_success
from jacta_rl.loss import make_ddpg_loss, sync_target_normalizer
from jacta_rl.networks import make_actor_critic
from jacta_rl.starts import evaluation_noise
from jacta_rl.threads import set_torch_threads
from jacta_rl.transforms import ABSORBING_KEY, replay_transform
from jacta_warp import Task, load_task
from jacta_warp.planner.demos import load_demos
from jacta_warp.simulator import resolve_device


def make_online_collector(env: JactaEnv, policy, episodes_per_batch: int) -> Collector:
    """Full episodes from TorchRL's Collector: [num_envs, horizon] per batch."""
    frames = episodes_per_batch * env.task.horizon
    return Collector(env, policy, frames_per_batch=frames, total_frames=-1, auto_register_policy_transforms=False)


def make_demo_collector(demos: str, task: Task, episodes_per_batch: int, device: torch.device) -> PlannerCollector:
    """Demonstrations checked against ``task`` (planned for it, finite, well masked) before any training."""
    return PlannerCollector(load_demos(demos, task), task.horizon, episodes_per_batch, device=device)


@torch.no_grad()
def success_rate(env: JactaEnv, policy) -> float:
    """Noiseless episodes from the env's first random draws: the share at the goal at the last step."""
    env.rewind()
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        rollout = env.rollout(env.task.horizon, policy, break_when_any_done=False)
    return is_success(rollout["next", "reward"][:, -1]).float().mean().item()


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", default="box_push_friction")
    parser.add_argument("--demos", required=True, help="a jacta-plan run's demos/ folder")
    parser.add_argument("--iterations", type=int, default=1000, help="cycles: collect, update, one Polyak step")
    parser.add_argument("--online-episodes", type=int, default=3, help="online episodes per iteration")
    parser.add_argument("--demo-episodes", type=int, default=1, help="demo episodes per iteration (25%%)")
    parser.add_argument("--updates", type=int, default=40, help="DDPG updates per iteration")
    parser.add_argument("--batch-size", type=int, default=256)
    parser.add_argument("--tau", type=float, default=0.05, help="Polyak factor, one step per iteration")
    parser.add_argument("--eval-every", type=int, default=50, help="iterations between evaluations")
    parser.add_argument(
        "--eval-episodes", type=int, default=10, help="the task's start distribution, else ±2 cm/rad around its start"
    )
    parser.add_argument("--device", default="cpu", help="cpu, cuda[:N] or auto")
    parser.add_argument("--torch-threads", type=int, default=0, help="torch CPU threads; 0: 1 on the CPU")
    parser.add_argument("--seed", type=int, default=0)
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> dict[str, float]:
    """Trains; returns the last iteration's losses and evaluation (``success``, ``success_nominal``)."""
    args = parse_args(argv)
    device, task = resolve_device(args.device), load_task(args.task)
    set_torch_threads(args.torch_threads, device)  # before the env and the loss, which warn about many CPU threads
    env = JactaEnv(task, num_envs=args.online_episodes, device=device, seed=args.seed)
    torch.manual_seed(args.seed)
    noise = evaluation_noise(task, 0.02, 0.02)  # the task's start distribution if it has one
    eval_env = JactaEnv(task, args.eval_episodes, device, start_noise=noise, seed=args.seed + 1)
    nominal_env = JactaEnv(task, 1, device, nominal_start=True, seed=args.seed + 2)

    # agent and loss: DDPGLoss with the action penalty, bootstrapping stopped at absorbing transitions
    actor, critic = make_actor_critic(task.nq + task.nv, task.nu)
    actor.to(device)
    critic.to(device)
    loss = make_ddpg_loss(actor, critic, gamma=0.98, horizon=task.horizon, terminated_key=ABSORBING_KEY)
    target_updater = SoftUpdate(loss, tau=args.tau)
    explore = TensorDictSequential(
        actor,
        AdditiveGaussianModule(env.action_spec, sigma_init=0.2, sigma_end=0.2, device=device),
        EGreedyModule(env.action_spec, eps_init=0.3, eps_end=0.3, device=device),
    )
    actor_optim = torch.optim.Adam(loss.actor_network_params.values(True, True), lr=1e-3)
    critic_optim = torch.optim.Adam(loss.value_network_params.values(True, True), lr=1e-3)

    # data: two collectors feeding one replay buffer, whose transform does the recipe's bookkeeping
    online = make_online_collector(env, explore, args.online_episodes)
    demos = make_demo_collector(args.demos, task, args.demo_episodes, device)
    buffer = TensorDictReplayBuffer(
        storage=LazyTensorStorage(1_000_000, device=device),
        batch_size=args.batch_size,
        transform=replay_transform(actor.module.normalizer),
    )

    result: dict[str, float] = {}
    for iteration, (online_batch, demo_batch) in enumerate(zip(online, demos, strict=False)):
        buffer.extend(online_batch.reshape(-1))  # the buffer's transform keeps the transition keys of each
        buffer.extend(demo_batch.reshape(-1))
        sync_target_normalizer(loss)  # target networks read inputs with the live statistics
        for _ in range(args.updates):
            losses = loss(buffer.sample())
            actor_optim.zero_grad()
            critic_optim.zero_grad()
            (losses["loss_actor"] + losses["loss_value"]).backward()
            actor_optim.step()
            critic_optim.step()
        target_updater.step()  # one Polyak step per iteration (cycle), not per update
        online.update_policy_weights_()
        result = {key: losses[key].item() for key in ("loss_actor", "loss_value")}
        if (iteration + 1) % args.eval_every == 0 or iteration + 1 == args.iterations:
            result |= {"success": success_rate(eval_env, actor), "success_nominal": success_rate(nominal_env, actor)}
            print(
                f"iteration {iteration + 1}: success {result['success']:.2f} (nominal start "
                f"{result['success_nominal']:.2f}), critic loss {result['loss_value']:.4f}",
                flush=True,
            )
        if iteration + 1 >= args.iterations:
            break
    online.shutdown()
    return result


if __name__ == "__main__":
    main()
