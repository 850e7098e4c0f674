"""DDPG with planner demonstrations in the replay buffer (paper Sec. 5, Appendix B, Table 3).

Training runs epochs x cycles; each cycle adds ``rollouts`` episodes to one replay buffer, of which
``DemoSchedule`` decides how many are planner demonstrations and the rest are online episodes of
the exploring policy, then makes ``updates`` DDPG updates on minibatches drawn from the whole
buffer (online episodes a cycle does not take wait for the next, and ``env_steps`` counts every
simulated step). Each epoch ends with ``eval_episodes`` noiseless episodes from draws of the task's
``start_distribution``, or for a task without one from starts drawn around its start (``eval_*_noise``),
and one from the task's own start; training stops early at success rate 1.0 on
the former. Every epoch writes ``checkpoint.pt`` first (write then rename), then ``metrics.csv``
(rewritten whole from the checkpoint's history, also write then rename) and TensorBoard scalars
(``tensorboard/``); ``jacta-train`` ends with ``learning_curve.png``. The checkpoint holds everything
a run carries from one epoch to the next (networks, optimisers, normaliser, replay buffer, collector
state and every random generator), so ``load`` continues exactly as the uninterrupted run would.
"""

from __future__ import annotations

import copy
import csv
import dataclasses
import io
import math
import pickle
import re
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule, TensorDictSequential
from torchrl.data import LazyTensorStorage, ReplayBuffer
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.objectives import SoftUpdate

from jacta_rl.buffers import DemoSchedule, her_relabel
from jacta_rl.checkpoint_checks import (
    COLLECTOR_COUNTERS,
    check_buffer,
    check_counts,
    check_history,
    check_imitation_only,
    check_optimizer,
    check_random_states,
    check_weights,
)
from jacta_rl.collectors import MixingCollector, PlannerCollector
from jacta_rl.env import JactaEnv, is_success
from jacta_rl.exploration import GaussianEpsilonNoise
from jacta_rl.loss import make_ddpg_loss, sync_target_normalizer
from jacta_rl.networks import DEFAULT_ACTIVATION, HIDDEN_ACTIVATIONS, Actor, make_actor_critic
from jacta_rl.pretrain import BetterOfTwo, pretrain
from jacta_rl.starts import evaluation_noise
from jacta_rl.threads import set_torch_threads
from jacta_rl.transforms import ABSORBING_KEY, AbsorbingSuccess, DropInvalid
from jacta_rl.update import (
    LOSS_KEYS,
    DDPGUpdater,
    UpdateMode,
    configure_optimizer,
    make_optimizers,
    resolve_update_mode,
)
from jacta_warp import distributed
from jacta_warp.config import Validated, bounded, parse
from jacta_warp.errors import RunFailed
from jacta_warp.files import read_json, write_file, write_text
from jacta_warp.planner.demos import load_demos
from jacta_warp.simulator import resolve_device
from jacta_warp.task import SEED_LIMIT, Task, as_task

CPU_ENV_LIMIT = 64
"""``env_device=auto`` keeps envs of at most this many worlds on the CPU beside a CUDA learner. Measured on one
H100 machine (2026-12-21): a cycle of 2 envs x 75 steps took 680 ms on CUDA and 135 ms with the CPU's mujoco
backend; a CUDA step costs about the same up to thousands of worlds, the CPU's grows with them (the crossover is
estimated from those per-step costs, not yet measured directly)."""

CHECKPOINT_VERSION = 3
"""3: the networks' hidden activation is the config's ``activation``; 2: one set of normaliser statistics
for state and goal (version 1 kept them apart). Version 2 checkpoints still load: their networks were tanh."""
READABLE_VERSIONS = (2, 3)
VERSION_2_ACTIVATION = "tanh"
"""The hidden activation of every version 2 checkpoint (TorchRL MLP's default, before ``activation``)."""


@dataclass(frozen=True, kw_only=True)
class TrainConfig(Validated):
    """Defaults from the paper's Table 3. Every number's range is declared with its field and checked when
    the config is built."""

    epochs: int | None = bounded(None, ge=0)
    """n_epochs; None takes the task's (Table 4); 0 trains nothing (an untrained checkpoint)."""
    cycles: int = bounded(50, ge=1)
    rollouts: int = bounded(2, ge=1)
    """Episodes added to the buffer per cycle (n_r = n_p + n_π)."""
    updates: int = bounded(40, ge=1)
    """DDPG updates per cycle (n_episode)."""
    batch_size: int = bounded(256, ge=1)
    buffer_size: int = bounded(1_000_000, ge=1)
    """Transitions kept in the replay buffer."""
    actor_lr: float = bounded(1e-3, gt=0)
    critic_lr: float = bounded(1e-3, gt=0)
    tau: float = bounded(0.05, gt=0, le=1)
    """Polyak factor of the target networks, applied once per cycle after its updates (Alg. 3)."""
    action_l2: float = bounded(1.0, ge=0)
    """Weight of the actor's squared-action penalty (the HER implementation the paper follows)."""
    gamma: float = bounded(0.98, ge=0, lt=1)
    """Discount; 0 is the one-step (myopic) target, 1 would leave the clipped value range unbounded."""
    absorbing_success: bool = True
    """Bootstrap no value past a successful transition (target = r = 0 there), i.e. treat the goal as a
    state the policy can hold. The paper's Q* bootstraps through it; with a fixed-start task whose demos
    end at the goal that leaves the reward signal to generalisation (see docs/learning.md)."""
    random_action_probability: float = bounded(0.3, ge=0, le=1)
    """η: chance of a uniformly random action during rollouts."""
    noise_std: float = bounded(0.2, ge=0)
    """Gaussian noise on the policy's action, in [-1, 1] units."""
    eval_episodes: int = bounded(10, ge=1)
    """Noiseless evaluation episodes per epoch with the training goals; ``success_rate``. Their starts are draws
    of the task's ``start_distribution`` if it has one, else drawn around its start state (the ``eval_*_noise``
    keys); the same draws every epoch (seed + 1). The nominal start is evaluated beside them
    (``success_rate_nominal``)."""
    eval_robot_noise: float = bounded(0.02, ge=0)
    """Half-width of the uniform perturbation of each robot joint's start, m or rad (``jacta_rl.starts``)."""
    eval_object_noise: float = bounded(0.02, ge=0)
    """Half-width of the start perturbation of the object in the horizontal plane: m for positions, rad for
    yaw (``jacta_rl.starts``). Both zero: every evaluation episode starts from the task's start state. Neither
    applies to a task with a ``start_distribution``: its own draws replace the perturbations."""
    demos: str | None = None
    """Folder of planner demonstrations (a jacta-plan run's demos/)."""
    demo_strategy: Literal["fixed", "decreasing", "initial", "none"] = "fixed"
    demo_ratio: float = bounded(0.25, ge=0, le=1)
    her_fraction: float = bounded(0.0, ge=0, le=1)
    """Fraction of transitions relabelled with future goals (0.5 or 0.8 for the HER baselines)."""
    goal_bias: float = bounded(1.0, ge=0, le=1)
    """Probability that an episode uses the task goal (else a sampled goal)."""
    imitation_steps: int = bounded(0, ge=0)
    """> 0: the imitation baseline, pre-training π_IL and the critic on successful demos for this many
    updates, then acting with the better of π and π_IL under the critic (needs ``demos``). π_IL alone is
    evaluated once before the first epoch (``summary.json``: ``imitation_only``)."""
    pretrain_critic: bool = True
    """With ``imitation_steps``: fit the critic to the demos' returns too (the paper's pre-training setting (2));
    false fits π_IL alone and the critic starts untrained (setting (1))."""
    activation: Literal["relu", "tanh"] = DEFAULT_ACTIVATION
    """Hidden-layer activation of actor, critic and π_IL: tanh (TorchRL MLP's default, every result here) or
    relu (the paper's Appendix B, which learned slower on the CPU tasks measured: docs/learning.md)."""
    device: str = "auto"
    update_mode: UpdateMode = "auto"
    """How a cycle's DDPG updates run (``jacta_rl.update``): ``eager`` (TorchRL's DDPGLoss), ``fused`` (the same
    losses as plain tensor code, fused Adam), ``graph`` (the fused cycle as one CUDA graph), or auto: graph on CUDA
    in one process, fused otherwise. Every mode draws the same minibatches and computes the same losses."""
    env_device: str = "auto"
    """Device of the training and evaluation envs and of the policy copy acting in them (synchronised with the
    learner's before every rollout): ``cpu``, ``cuda[:N]``, or auto: the CPU when the learner is on CUDA with at
    most ``CPU_ENV_LIMIT`` worlds per env (a handful of worlds is no work for a GPU, and each step costs it
    launches and host round trips), else the learner's device."""
    backend: Literal["warp", "mujoco", "auto"] = "auto"
    """Simulator of the envs: MuJoCo Warp, MuJoCo's threaded C rollout (CPU only), or auto (warp on CUDA,
    mujoco on the CPU: jacta_warp/backends.py)."""
    torch_threads: int = bounded(0, ge=0)
    """Torch intra-op CPU threads; 0 picks them from the device: 1 on the CPU (fastest for these small networks
    next to the simulator, measured in benchmarks/results/threads_cpu_*.json), torch's default on CUDA
    (``jacta_rl.threads``). Set for the whole process; each metrics row records the count in use."""
    seed: int = bounded(0, ge=0, lt=SEED_LIMIT)
    """As the planner's and the task's seeds: below 2**63 (the envs and ranks draw from seed + 1, seed + 2 and
    seed + rank * ``distributed.SEED_STRIDE``, each inside a torch generator's [0, 2**64))."""


def resolve_env_device(requested: str, learner: torch.device, worlds: int) -> torch.device:
    """The envs' device for ``env_device=requested`` beside a learner on ``learner``, for envs of at most ``worlds``
    worlds (``TrainConfig.env_device``)."""
    if requested != "auto":
        try:
            return resolve_device(requested)
        except ValueError as err:
            raise ValueError(f"env_device: {err}") from err
    return torch.device("cpu") if learner.type == "cuda" and worlds <= CPU_ENV_LIMIT else learner


def task_metadata(task: Task) -> dict:
    """What deployment needs to map the policy onto a robot."""
    m = task.mj_model
    return {
        "task": task.name,
        "task_digest": task.digest,
        "robot_joints": list(task.spec.robot_joints),
        "object_joints": list(task.spec.object_joints),
        "actuators": [m.actuator(int(a)).name for a in task.actuators.cpu()],
        "action_magnitude": task.action_magnitude.cpu().tolist(),
        "ctrl_lower": task.ctrl_lower.cpu().tolist(),
        "ctrl_upper": task.ctrl_upper.cpu().tolist(),
        "action_time_step": task.action_time_step,
        "physics_timestep": task.timestep,
        "nq": task.nq,
        "nv": task.nv,
    }


def read_checkpoint(path: Path, device: torch.device | str = "cpu") -> object:
    """``torch.load`` with ``weights_only=True``: tensors and plain containers only, so a crafted file runs no
    code. An unreadable file or one holding other objects is a ``ValueError`` naming it."""
    try:
        return torch.load(path, map_location=device, weights_only=True)
    except pickle.UnpicklingError as err:
        if _NO_PICKLE in str(err):  # bytes that are no pickle at all (random, damaged): unreadable, not refused
            raise ValueError(f"cannot read checkpoint {path}: {_unreadable(path, err)}") from err
        lines = [line.strip() for line in str(err).splitlines()[1:]]
        detail = [line for line in lines if line and not line.startswith(("Please file", "Check the documentation"))]
        raise ValueError(
            f"cannot read checkpoint {path}: it holds more than tensors and plain data, so it was not unpickled "
            f"({detail[-1] if detail else 'weights-only load refused'})"
        ) from err
    except Exception as err:
        raise ValueError(f"cannot read checkpoint {path}: {_unreadable(path, err)}") from err


_NO_PICKLE = "Unsupported operand"
"""How torch's weights-only unpickler names a byte that is no pickle operation at all."""


def _unreadable(path: Path, err: Exception) -> str:
    """Why ``torch.load`` could not read ``path``, in words: torch names an empty file ``EOFError()`` and a file of
    neither of its formats (zip archive, legacy pickle) by a bare byte value (``KeyError: '101'``)."""
    try:
        with open(path, "rb") as file:
            head = file.read(4)
    except OSError as os_err:
        return os_err.strerror or str(os_err)
    if not head:
        return "the file is empty"
    if not head.startswith((b"PK\x03\x04", b"\x80")):
        return "not a file torch.save wrote (neither a zip archive nor a pickle)"
    operand = re.search(rf"{_NO_PICKLE} (\d+)", str(err))
    if operand:
        return f"truncated or corrupt (byte 0x{int(operand[1]):02x} is no pickle operation)"
    text = str(err).strip().strip("'")
    first = text.splitlines()[0].split(". ")[0] if text else repr(err)
    return f"truncated or corrupt ({first})" if head.startswith(b"PK") else first


class Trainer:
    """Builds env, networks, loss, buffer and optimisers; ``train()`` runs the epochs."""

    def __init__(self, task: Task | str, config: TrainConfig, out: Path):
        self.task = as_task(task)
        self.config = config
        self.out = Path(out)
        if distributed.is_main():  # under torchrun only rank 0 writes
            self.out.mkdir(parents=True, exist_ok=True)
        self.device = resolve_device(distributed.local_device(config.device))
        seed = distributed.rank_seed(config.seed)  # each rank its own episodes; rank 0: config.seed
        torch.manual_seed(seed)
        self.generator = torch.Generator(self.device).manual_seed(seed)
        task = self.task
        self.env_device = resolve_env_device(config.env_device, self.device, max(config.rollouts, config.eval_episodes))
        self.torch_threads = set_torch_threads(config.torch_threads, self.env_device)  # the CPU work is the envs'
        self.env = JactaEnv(
            task, config.rollouts, self.env_device, goal_bias=config.goal_bias, seed=seed, backend=config.backend
        )
        noise = evaluation_noise(task, config.eval_robot_noise, config.eval_object_noise)
        self.eval_env = JactaEnv(
            task,
            config.eval_episodes,
            self.env_device,
            goal_bias=config.goal_bias,
            start_noise=noise,
            seed=config.seed + 1,
            backend=config.backend,
        )
        """Evaluation on the stated start distribution (the task's, else ``eval_*_noise``), the same draws every
        epoch."""
        # with the task's one goal every nominal episode is the same: one is enough
        fixed_goal = config.goal_bias >= 1.0 and task.goal_lower is None
        self.eval_env_nominal = JactaEnv(
            task,
            1 if fixed_goal else config.eval_episodes,
            self.env_device,
            goal_bias=config.goal_bias,
            nominal_start=True,
            seed=config.seed + 2,
            backend=config.backend,
        )
        """Evaluation from the task's own start state."""
        state_dim = task.nq + task.nv
        self.actor, self.critic = make_actor_critic(state_dim, task.nu, activation=config.activation)
        self.actor.to(self.device)
        self.critic.to(self.device)
        self.normalizer = self.actor.module.normalizer
        self.loss = make_ddpg_loss(self.actor, self.critic, config.gamma, task.horizon, config.action_l2, ABSORBING_KEY)
        self.absorbing = AbsorbingSuccess(config.absorbing_success)
        self.drop_invalid = DropInvalid()
        self.updater = SoftUpdate(self.loss, tau=config.tau)
        self.update_mode = resolve_update_mode(config.update_mode, self.device, distributed.active())
        self.actor_optim, self.critic_optim = make_optimizers(
            self.loss, self.update_mode, config.actor_lr, config.critic_lr
        )
        self.ddpg = DDPGUpdater(
            self.loss,
            self.actor_optim,
            self.critic_optim,
            gamma=config.gamma,
            horizon=task.horizon,
            mode=self.update_mode,
            generator=self.generator,
            after_backward=distributed.average_gradients if distributed.active() else None,
        )
        """The cycle's DDPG updates; minibatch indices come from ``generator``."""
        schedule = DemoSchedule(config.demo_strategy if config.demos else "none", config.demo_ratio)
        demos = load_demos(config.demos, task) if config.demos else None  # checked before training starts
        planner = (
            PlannerCollector(demos, task.horizon, config.rollouts, seed=seed, device=self.device)
            if demos is not None
            else None
        )
        self.actor_il, self.pretrain_losses = self._pretrain(planner) if config.imitation_steps > 0 else (None, {})
        """π_IL and the final losses of its pre-training (``loss_imitation``, ``loss_value``)."""
        self.acting = self.actor
        if self.actor_il is not None:
            with warnings.catch_warnings():  # this second init_ is meant: TorchRL warns on any after the first
                warnings.filterwarnings("ignore", "Updated already initialized", UserWarning)
                self.updater.init_()  # target networks start from the pre-trained critic
            self.acting = TensorDictModule(
                BetterOfTwo(self.actor.module, self.actor_il, self.critic.module),
                in_keys=["observation", "goal"],
                out_keys=["action"],
            )
        on_learner = self.env_device == self.device
        self._acting_copy = None if on_learner else copy.deepcopy(self.acting).to(self.env_device)
        """The acting policy on the envs' device when that is not the learner's (``sync_env_policy`` fills it)."""
        self.explore = TensorDictSequential(
            self.env_acting, GaussianEpsilonNoise(config.noise_std, config.random_action_probability)
        )
        self.buffer = ReplayBuffer(
            storage=LazyTensorStorage(config.buffer_size, device=self.device), batch_size=config.batch_size
        )
        self.mixer = MixingCollector(
            self._online_episodes(), planner, schedule, config.rollouts, task.horizon, device=self.device
        )
        self._batches = iter(self.mixer)
        self.epoch = 0
        self.env_steps = 0
        """Every step the training envs simulated (all ranks), also of episodes still waiting in the mixer."""
        self.demo_steps = 0
        """Demonstration steps added to the replay buffer (horizon per demo episode, padding included; all ranks)."""
        self.demo_transitions = 0
        """The real planner transitions among ``demo_steps`` (padding excluded; all ranks)."""
        self.eval_env_steps = 0
        """Steps of the evaluation episodes (both evaluation sets)."""
        self.history: list[dict] = []
        self.imitation_only: dict | None = None
        """π_IL acting alone, evaluated once before the first epoch (``imitation_only_evaluation``); None without
        pre-training."""
        self.saved_epoch: int | None = None
        """Epoch of ``<out>/checkpoint.pt`` as this trainer last wrote or loaded it (None: not yet)."""
        self._writer = None
        distributed.broadcast_modules(self.loss, self.actor_il)  # every rank starts from rank 0's networks

    # ------------------------------------------------------------------------- pieces
    def _pretrain(self, planner: PlannerCollector | None) -> tuple[Actor, dict[str, float]]:
        """π_IL and the critic fitted to the demonstrations that reach their goal (Appendix B); π_IL and the
        final losses."""
        if planner is None:
            raise ValueError("imitation_steps > 0 needs demos=<folder of planner demonstrations>")
        episodes = planner.episodes
        episodes = episodes[is_success(episodes["next", "reward"]).flatten(1).any(1)]
        if episodes.batch_size[0] == 0:
            raise ValueError(f"no demonstration in {self.config.demos} reaches its goal")
        flat = episodes.reshape(-1)
        self.normalizer.update(torch.cat((flat["observation"], flat["goal"]), -1))
        actor_il = Actor(self.task.nq + self.task.nv, self.task.nu, activation=self.config.activation).to(self.device)
        actor_il.normalizer = self.normalizer  # one set of input statistics for all networks
        losses = pretrain(
            actor_il,
            self.critic.module if self.config.pretrain_critic else None,
            episodes,
            self.config.gamma,
            self.config.imitation_steps,
            self.config.batch_size,
            self.config.actor_lr,
            self.generator,
        )
        return actor_il, losses

    @property
    def env_acting(self) -> TensorDictModule:
        """The acting policy where the envs run: ``acting`` itself, or its copy on the envs' device."""
        return self.acting if self._acting_copy is None else self._acting_copy

    def sync_env_policy(self) -> None:
        """Copy the learner's acting weights (and normaliser statistics) into the envs' policy, where that is a copy
        on another device: one transfer per rollout, none per step."""
        if self._acting_copy is not None:
            self._acting_copy.load_state_dict(self.acting.state_dict())

    def _online_episodes(self):
        """Endless exploring-policy episodes [rollouts, horizon] of the env, on the learner's device."""
        while True:
            self.sync_env_policy()
            with set_exploration_type(ExplorationType.RANDOM), torch.no_grad():
                episodes = self.env.rollout(self.task.horizon, self.explore, break_when_any_done=False, auto_reset=True)
            yield episodes.to(self.device)  # outside the with: a suspended generator must not keep grad mode off

    def collect(self, success_rate: float) -> TensorDict:
        """One cycle's episodes [rollouts, horizon] from the mixing collector (demonstrations first)."""
        self.mixer.set_progress(self.epoch, success_rate)
        online, demo, real = self.mixer.online_frames, self.mixer.demo_frames, self.mixer.demo_transitions
        batch = next(self._batches)
        self.env_steps += distributed.all_sum(self.mixer.online_frames - online)
        self.demo_steps += distributed.all_sum(self.mixer.demo_frames - demo)
        self.demo_transitions += distributed.all_sum(self.mixer.demo_transitions - real)
        if self.config.her_fraction > 0:
            batch = her_relabel(batch, self.task, self.config.her_fraction, self.generator)
        return self.absorbing(batch)

    def update(self) -> dict[str, float]:
        """``updates`` DDPG steps on minibatches from the whole buffer (``self.ddpg``, ``update_mode``), then one
        Polyak step of the target networks (Alg. 3); mean losses. The loss sums are read here, once per cycle: a
        non-finite one stops training on every rank at the same cycle."""
        sync_target_normalizer(self.loss)
        updates = self.config.updates
        sums = self.ddpg.run(self.buffer.storage, len(self.buffer), updates, self.config.batch_size)
        means = dict(zip(LOSS_KEYS, (sums / updates).tolist(), strict=True))  # the cycle's one read of the device
        here = not all(math.isfinite(v) for v in means.values())
        if distributed.all_sum(int(here)):  # every rank stops at the same cycle
            found = ", ".join(f"mean {key} {value:g}" for key, value in means.items()) if here else "on another rank"
            raise RunFailed(self._diverged(f"a non-finite loss in the cycle's updates ({found})"))
        self.updater.step()
        return means

    @torch.no_grad()
    def evaluate(self, env: JactaEnv | None = None, policy: TensorDictModule | None = None) -> tuple[float, float]:
        """Noiseless episodes of ``policy`` (default: the acting policy) in ``env`` (default ``eval_env``) from its
        first random draws: success rate at the last step, and the median final d(s, s_g) / d(s_0, s_g)."""
        env = self.eval_env if env is None else env
        if policy is None:
            self.sync_env_policy()
            policy = self.env_acting
        elif self.env_device != self.device:
            policy = copy.deepcopy(policy).to(self.env_device)
        env.rewind()
        self.eval_env_steps += env.num_envs * self.task.horizon
        with set_exploration_type(ExplorationType.DETERMINISTIC):
            rollout = env.rollout(self.task.horizon, policy, break_when_any_done=False)
        ratio = env.distance_to_goal(rollout["next", "observation"][:, -1]) / env.start_distance
        successes = is_success(rollout["next", "reward"][:, -1])
        return int(successes.sum()) / successes.numel(), float(ratio.median())  # an exact fraction, 9 / 10 = 0.9

    def imitation_only_evaluation(self) -> dict:
        """π_IL acting alone (no RL, no critic) on both evaluation sets, with the pre-training's final losses."""
        actor_il = TensorDictModule(self.actor_il, in_keys=["observation", "goal"], out_keys=["action"])
        success, distance = self.evaluate(policy=actor_il)
        nominal, nominal_distance = self.evaluate(self.eval_env_nominal, actor_il)
        return {
            "success_rate": success,
            "eval_distance_ratio": distance,
            "success_rate_nominal": nominal,
            "eval_distance_ratio_nominal": nominal_distance,
            **self.pretrain_losses,
        }

    # ------------------------------------------------------------------------- loop
    @property
    def planned_epochs(self) -> int:
        """The epoch budget: the config's ``epochs``, else the task's (Table 4)."""
        return self.task.spec.learning.epochs if self.config.epochs is None else self.config.epochs

    def nothing_to_train(self) -> str | None:
        """Why ``train`` would run no epoch (the budget is spent, or the last epoch's evaluation reached success
        rate 1.0, where training stops), else None."""
        if self.epoch >= self.planned_epochs:
            return f"it has trained {self.epoch} epoch(s) and epochs={self.planned_epochs}: raise epochs= to train on"
        if self.history and self.history[-1]["success_rate"] >= 1.0:
            return f"its epoch {self.epoch} reached success rate 1.0, where training stops"
        return None

    def train(self, progress_bar: bool = True) -> list[dict]:
        from tqdm import tqdm

        if self.actor_il is not None and self.imitation_only is None and distributed.is_main():
            self.imitation_only = self.imitation_only_evaluation()  # a resumed run keeps its checkpoint's
        epochs = self.planned_epochs
        success = self.history[-1]["success_rate"] if self.history else 0.0
        if self.history and distributed.is_main():
            self._write_metrics()  # a resumed run: the checkpoint's rows (a kill may have cut the last one)
        bar = tqdm(total=epochs, initial=self.epoch, unit="epoch", disable=not progress_bar)
        try:  # closed also when Ctrl-C stops training, so the CLI's last line stands on its own
            return self._train_epochs(epochs, success, bar)
        finally:
            bar.close()

    def _train_epochs(self, epochs: int, success: float, bar) -> list[dict]:
        while self.epoch < epochs and success < 1.0:
            start = time.perf_counter()
            losses = {"loss_actor": 0.0, "loss_value": 0.0}
            for _ in range(self.config.cycles):
                episodes = self.collect(success).reshape(-1)
                episodes = self.drop_invalid.inv(episodes)  # a non-finite action or world is no transition
                self.normalizer.update(
                    distributed.all_gather_cat(torch.cat((episodes["observation"], episodes["goal"]), -1))
                )
                self.buffer.extend(episodes)
                losses = self.update()
            self._check_finite_weights()
            evaluation = (self.evaluate(), self.evaluate(self.eval_env_nominal)) if distributed.is_main() else None
            (success, distance), (nominal, nominal_distance) = distributed.broadcast_object(evaluation)
            self.epoch += 1
            row = {
                "epoch": self.epoch,
                "env_steps": self.env_steps,
                "demo_steps": self.demo_steps,
                "demo_transitions": self.demo_transitions,
                "eval_env_steps": self.eval_env_steps,
                "success_rate": success,
                "eval_distance_ratio": distance,
                "success_rate_nominal": nominal,
                "eval_distance_ratio_nominal": nominal_distance,
                **losses,
                "seconds": time.perf_counter() - start,
                "torch_threads": self.torch_threads,
            }
            self.history.append(row)
            if distributed.is_main():  # checkpoint first: a kill after it loses no epoch's row
                self.save(self.out / "checkpoint.pt")
                self._log(row)
            bar.update(1)
            bar.set_postfix(success=f"{success:.2f}", critic=f"{losses['loss_value']:.3f}")
        return self.history

    def _check_finite_weights(self) -> None:
        """``RunFailed`` unless every parameter and buffer (normaliser statistics, target networks, π_IL) is finite;
        run before the epoch's checkpoint, so a checkpoint never holds non-finite weights."""
        modules = {"actor": self.actor, "critic": self.critic, "target": self.loss, "actor_il": self.actor_il}
        bad = first_non_finite({name: module.state_dict() for name, module in modules.items() if module is not None})
        if bad is not None:
            raise RunFailed(self._diverged(f"non-finite {bad}"))

    def _diverged(self, what: str) -> str:
        kept = (
            f"{self.out / 'checkpoint.pt'} keeps epoch {self.epoch}, the last that ended finite"
            if self.epoch > 0
            else "no checkpoint was written"
        )
        return (
            f"training diverged in epoch {self.epoch + 1}: {what}; {kept}. Lower actor_lr / critic_lr, "
            "or check the demonstrations"
        )

    def _log(self, row: dict) -> None:
        """``metrics.csv`` (whole, from the history) and the epoch's TensorBoard scalars (``<out>/tensorboard``)."""
        self._write_metrics()
        if self._writer is None:
            from torch.utils.tensorboard import SummaryWriter

            self._writer = SummaryWriter(str(self.out / "tensorboard"))
        for key, value in row.items():
            if key != "epoch":
                self._writer.add_scalar(key, value, global_step=row["env_steps"])
        self._writer.flush()

    def _write_metrics(self) -> None:
        """``<out>/metrics.csv``: one row per epoch of the history (write then rename); a column added since an
        older checkpoint's rows is empty in them."""
        out = io.StringIO()
        columns = list(dict.fromkeys(key for row in self.history for key in row))
        writer = csv.DictWriter(out, fieldnames=columns, restval="", lineterminator="\n")
        writer.writeheader()
        writer.writerows(self.history)
        write_text(self.out / "metrics.csv", out.getvalue())

    # ------------------------------------------------------------------------- checkpoints
    def _generators(self) -> dict[str, torch.Generator]:
        """Every random generator a training run draws from besides torch's global ones."""
        return {"trainer": self.generator, "env": self.env.generator, "eval_env": self.eval_env.generator}

    def _random_state(self) -> dict:
        """States [uint8] of torch's global generators (CPU, and this process's CUDA device) and of ``_generators``."""
        state = {"torch": torch.get_rng_state()}
        if self.device.type == "cuda":
            state["cuda"] = torch.cuda.get_rng_state(self.device)
        state.update({name: g.get_state() for name, g in self._generators().items()})
        return state

    def _set_random_state(self, state: dict) -> None:
        torch.set_rng_state(state["torch"].cpu())
        if "cuda" in state and self.device.type == "cuda":
            torch.cuda.set_rng_state(state["cuda"].cpu(), self.device)
        for name, generator in self._generators().items():
            generator.set_state(state[name].cpu())

    def _buffer_state(self) -> dict:
        """The filled part of the replay buffer (flat keys, CPU) and its writer's position."""
        size = len(self.buffer)
        stored = self.buffer.storage[:size].cpu().clone().flatten_keys(".").to_dict() if size else {}
        return {"transitions": stored, "size": size, "writer": self.buffer.writer.state_dict()}

    def _set_buffer_state(self, state: dict) -> None:
        self.buffer.empty()
        if state["size"]:
            stored = TensorDict(state["transitions"], batch_size=[state["size"]]).unflatten_keys(".")
            self.buffer.extend(stored.to(self.device))
        self.buffer.writer.load_state_dict(state["writer"])

    def save(self, path: Path) -> None:
        """Actor, critic (with the shared normaliser), optimisers, config and task metadata, and what an
        exact continuation needs: replay buffer, collector state and random generators."""
        state = {
            "version": CHECKPOINT_VERSION,
            "actor": self.actor.state_dict(),
            "critic": self.critic.state_dict(),
            "actor_il": self.actor_il.state_dict() if self.actor_il is not None else None,
            "target": self.loss.state_dict(),
            "actor_optim": self.actor_optim.state_dict(),
            "critic_optim": self.critic_optim.state_dict(),
            "config": dataclasses.asdict(self.config),
            "task": task_metadata(self.task),
            "epoch": self.epoch,
            "env_steps": self.env_steps,
            "demo_steps": self.demo_steps,
            "demo_transitions": self.demo_transitions,
            "eval_env_steps": self.eval_env_steps,
            "history": self.history,
            "imitation_only": self.imitation_only,
            "random": self._random_state(),
            "collector": dict(self.mixer.state_dict()),
            "replay_buffer": self._buffer_state(),
        }
        path = Path(path)
        write_file(path, lambda tmp: torch.save(state, tmp))
        if path.resolve() == (self.out / "checkpoint.pt").resolve():
            self.saved_epoch = self.epoch

    def load(self, path: Path) -> None:
        """Resume from ``save`` where it stopped (exactly, for checkpoints with replay buffer, collector and
        random states). The whole file is checked before anything is restored (``jacta_rl.checkpoint_checks``): a
        checkpoint of another task, format or network size, or holding a value no run writes, is a ``ValueError``
        naming the file. This trainer's config is kept where the file also holds it (optimiser learning rates,
        the loss's ``gamma``)."""
        path = Path(path)
        state = read_checkpoint(path, self.device)
        if not isinstance(state, dict) or state.get("version") not in READABLE_VERSIONS:
            raise ValueError(f"{path} is not a jacta-train checkpoint (version {CHECKPOINT_VERSION})")
        trained = checkpoint_activation(state, path)
        if trained != self.config.activation:  # the weights fit either network: loading would change the policy
            raise ValueError(f"{path} was trained with activation={trained}, not {self.config.activation}")
        saved = state.get("task") if isinstance(state.get("task"), dict) else {}
        if saved.get("task") != self.task.name:
            raise ValueError(f"{path} was trained on task {saved.get('task')!r}, not {self.task.name!r}")
        if saved.get("task_digest") != self.task.digest:
            raise ValueError(
                f"{path} was trained with other task files than those of {self.task.name!r} now (content digest "
                f"{str(saved.get('task_digest'))[:12]}, now {self.task.digest[:12]}): resume it with the files it was "
                "trained with, or train again"
            )
        parse(TrainConfig, _saved_config(state, path), f"{path}'s config")
        self._check_checkpoint(state, path)
        self.actor.load_state_dict(state["actor"])
        self.critic.load_state_dict(state["critic"])
        if self.actor_il is not None and state.get("actor_il") is not None:
            self.actor_il.load_state_dict(state["actor_il"])
        self.loss.load_state_dict({**state["target"], **self._loss_settings()})
        for optimizer, name in ((self.actor_optim, "actor_optim"), (self.critic_optim, "critic_optim")):
            ours = [{k: v for k, v in group.items() if k != "params"} for group in optimizer.param_groups]
            optimizer.load_state_dict(state[name])
            for group, settings in zip(optimizer.param_groups, ours, strict=True):
                group.update(settings)  # this run's learning rates and kernel flags, not the saved run's
            configure_optimizer(optimizer, self.update_mode)  # step counts where this mode's kernel reads them
        self.ddpg.reset()
        self.epoch, self.env_steps, self.history = state["epoch"], state["env_steps"], state["history"]
        self.demo_steps, self.eval_env_steps = state.get("demo_steps", 0), state.get("eval_env_steps", 0)
        self.demo_transitions = state.get("demo_transitions", 0)  # 0 for a checkpoint written before it was counted
        self.imitation_only = state.get("imitation_only")
        # checkpoints written before these were saved continue with fresh generators and an empty buffer
        if "random" in state:
            self._set_random_state(state["random"])
        if "collector" in state:
            self.mixer.load_state_dict(state["collector"])
        if "replay_buffer" in state:
            self._set_buffer_state(state["replay_buffer"])
        if path.resolve() == (self.out / "checkpoint.pt").resolve():
            self.saved_epoch = self.epoch

    def _loss_settings(self) -> dict[str, torch.Tensor]:
        """Entries of the loss's state dict that this trainer's config sets (its value estimator's ``gamma``),
        not weights: a resume keeps them, so ``gamma=`` given on resuming is the one used."""
        return {key: value for key, value in self.loss.state_dict().items() if key.startswith("_value_estimator.")}

    def _check_checkpoint(self, state: dict, path: Path) -> None:
        """Every part ``load`` restores fits this trainer (``jacta_rl.checkpoint_checks``), so a bad file is one
        line naming it and nothing of this trainer has changed."""
        task = self.task
        sizes = f"the networks of task {task.name} (nq + nv = {task.nq + task.nv}, nu = {task.nu})"
        modules = {"actor": self.actor, "critic": self.critic, "target": self.loss}
        if self.actor_il is not None and state.get("actor_il") is not None:
            modules["actor_il"] = self.actor_il
        for name, module in modules.items():
            weights = state.get(name)
            if name == "target" and isinstance(weights, dict):
                weights = {**weights, **self._loss_settings()}
            check_weights(module, weights, path, name, sizes)
        bad = first_non_finite({name: state[name] for name in modules})
        if bad is not None:  # training never saves these: the file was edited or damaged
            raise ValueError(f"{path}: non-finite {bad}; training never writes them, so the file is not as saved")
        check_optimizer(self.actor_optim, state.get("actor_optim"), path, "actor_optim")
        check_optimizer(self.critic_optim, state.get("critic_optim"), path, "critic_optim")
        check_history(state, path)
        check_imitation_only(state.get("imitation_only"), path)
        if "random" in state:
            generators = {"torch": torch.default_generator, **self._generators()}
            check_random_states(state["random"], generators, path)
        if "collector" in state:
            collector = state["collector"]
            if not isinstance(collector, dict):
                raise ValueError(f"{path}: collector is not a collector's state")
            check_counts(collector, COLLECTOR_COUNTERS, f"{path}: collector", required=("cycle", "epoch", "batches"))
            if isinstance(collector.get("planner"), dict):
                check_counts(collector["planner"], ("batches", "traj"), f"{path}: collector.planner", ("batches",))
        if "replay_buffer" in state:
            state_dim = (task.nq + task.nv,)
            layout = {key: state_dim for key in ("observation", "goal", "next.observation", "next.goal")}
            check_buffer(state["replay_buffer"], {**layout, "action": (task.nu,)}, path)


def first_non_finite(parts: dict[str, dict]) -> str | None:
    """The first floating-point tensor of ``{module name: state dict}`` that is not finite, as
    ``"<module> weights (<key>)"``; None when every one is (entries that are not tensors are skipped)."""
    for name, weights in parts.items():
        for key, value in weights.items():
            if isinstance(value, torch.Tensor) and value.is_floating_point() and not bool(value.isfinite().all()):
                return f"{name} weights ({key})"
    return None


def planner_cost(demos: str | None) -> dict | None:
    """What the demonstrations cost the planner, from the jacta-plan run folder holding ``demos`` (its
    ``summary.json``): nodes expanded (one action each) and search seconds; None without one, or with one that is
    corrupt or holds other than node counts and a finite number of seconds (those were copied into the summary)."""
    if demos is None:
        return None
    path = Path(demos).parent / "summary.json"
    try:
        summary = read_json(path)
        nodes, seconds = summary["nodes"], summary["search_seconds"]
    except (ValueError, KeyError, TypeError):  # DataFileError (missing, corrupt) is a ValueError
        return None

    def count(v) -> bool:
        return isinstance(v, int) and not isinstance(v, bool) and v >= 0

    number = isinstance(seconds, int | float) and not isinstance(seconds, bool) and math.isfinite(seconds)
    if not (isinstance(nodes, list) and all(count(n) for n in nodes) and number and seconds >= 0):
        return None
    return {"planner_run": str(path.parent), "nodes": sum(nodes), "seconds": seconds}


def run_summary(trainer: Trainer) -> dict:
    """What jacta-train's ``summary.json`` holds: the configuration, the torch threads in use, the planner's
    cost of the demonstrations (``planner_cost``), π_IL's evaluation alone (``imitation_only``, None without
    pre-training) and the history of every epoch."""
    return {
        "config": dataclasses.asdict(trainer.config),
        "torch_threads": trainer.torch_threads,
        "planner_cost": planner_cost(trainer.config.demos),
        "imitation_only": trainer.imitation_only,
        "history": trainer.history,
    }


def checkpoint_config(path: Path) -> dict:
    """The ``TrainConfig`` (as a dict) a checkpoint was trained with, read without loading its tensors."""
    try:
        state = torch.load(Path(path), map_location="cpu", mmap=True, weights_only=True)
    except Exception:
        state = read_checkpoint(Path(path))  # raises its one-line error
    return _saved_config(state, path)


def _saved_config(state: object, path: Path) -> dict:
    """The config of checkpoint ``state`` (read from ``path``) with its networks' activation, unchecked:
    TrainConfig's validation judges the whole config."""
    config = state.get("config") if isinstance(state, dict) else None
    if not isinstance(config, dict):
        raise ValueError(f"{path} is not a jacta-train checkpoint (no config)")
    return {**config, "activation": _stored_activation(state)}


def _stored_activation(state: dict) -> object:
    """The hidden activation a checkpoint's networks were trained with, as stored: its config's (version 3), tanh
    for version 2 (``VERSION_2_ACTIVATION``)."""
    if state.get("version") == 2:
        return VERSION_2_ACTIVATION
    config = state.get("config")
    return config.get("activation") if isinstance(config, dict) else None


def checkpoint_activation(state: dict, path: Path | str) -> str:
    """``_stored_activation`` of checkpoint ``state`` (read from ``path``); one that is none of
    ``HIDDEN_ACTIVATIONS`` is a ValueError naming the file."""
    activation = _stored_activation(state)
    if activation not in HIDDEN_ACTIVATIONS:
        raise ValueError(
            f"{path}: its config's activation {activation!r} is not one of {', '.join(HIDDEN_ACTIVATIONS)}"
        )
    return activation
