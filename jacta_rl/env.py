"""JactaEnv: a TorchRL ``EnvBase`` of ``num_envs`` goal-conditioned worlds of one task.

One env step is one base action step (``task.action_time_step``, 0.4 s) with the planner's
first-order-hold position control, so a policy transition means what a demonstration transition
means. Keys, batch [num_envs]:

    observation  [N, nq + nv]  state s = (qpos, qvel); an observation key
    goal         [N, nq + nv]  goal state s_g of the episode; an observation key
    action       [N, nu]       in [-1, 1], scaled by the task's α_max to a relative position command
    reward       [N, 1]        Eq. 1: 0 if d(s', s_g) / d(s_0, s_g) <= ε else -1; success is reward == 0
                               (``is_success``)
    done/terminated/truncated [N, 1]: truncated at the task horizon n_steps; terminated when invalid
    invalid      [N, 1]        a done key: the step is no real transition: a non-finite action, or the simulation
                               of the world became invalid (non-finite or out of bounds); ``next/observation``
                               is then not where the action led, so such a row must never train a policy (a
                               subset of terminated, so it ends no episode of its own)

``env.observation_keys`` is therefore ``['goal', 'observation']``: a policy built from them reads the state and the
goal only. TorchRL carries no other per-step output than observations, rewards and dones (a done key ends the
episode, a reward key is summed and scaled by reward transforms), so success is not a key of its own: it is the
Eq. 1 reward, ``is_success(td["next", "reward"])``.

An action outside [-1, 1] is executed clamped (the first time with a warning); ``out_of_range="raise"`` refuses it
instead. The env never writes into its input, as TorchRL envs do not: the rollout (of this env, a ``SerialEnv``, a
``ParallelEnv`` or a ``TransformedEnv`` of it, or a collector) keeps the policy's action, and
``jacta_rl.transforms.replay_transform`` stores the executed one in the replay buffer. An action of another real
dtype (float64, an integer) is executed as float32, the action spec's; a bool or complex one is a ``TypeError``.
Resets honour TorchRL's ``"_reset"`` mask: only the masked worlds get a new start and goal. Starts are the task's
(``Task.sample_starts``: its start distribution, or the nominal start; ``nominal_start`` keeps the nominal one),
perturbed by ``start_noise`` if given (``jacta_rl.starts``); goals are the task's (``Task.sample_goals``: its goal
distribution, or the nominal goal), goals sampled from the state bounds (``goal_bias`` < 1), or those of
``goal_fn``.
"""

from __future__ import annotations

import numbers
import warnings
from collections.abc import Callable
from typing import Literal

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from jacta_rl.starts import StartNoise, perturb_start
from jacta_rl.threads import warn_many_cpu_threads
from jacta_warp.backends import make_sim
from jacta_warp.planner.goals import GoalSampler
from jacta_warp.planner.rewards import weighted_distance
from jacta_warp.simulator import resolve_device, start_state, state_at
from jacta_warp.task import Task, as_seed, as_task

TORCH_SEED_LIMIT = 2**64
"""The env's own seeds: any that torch's generator takes as itself (train derives seed + 1, + 2, rank strides)."""
ACTION_DTYPE = torch.float32
"""The action spec's dtype: actions of another real dtype are executed as it."""
SUCCESS_REWARD = 0.0
"""Eq. 1's reward of a step whose next state meets the goal threshold; every other step's is -1."""


def is_success(reward: torch.Tensor) -> torch.Tensor:
    """bool, the shape of ``reward``: the steps whose Eq. 1 reward (of the env, a demonstration or a relabelled
    goal) marks the goal reached."""
    return reward == SUCCESS_REWARD


class JactaEnv(EnvBase):
    """Goal-conditioned batched env over a simulator of either backend.

    Args:
        task: a Task or a task name.
        num_envs: number of parallel worlds (or give ``batch_size=[N]``, as TorchRL envs take it).
        device: cpu (also for None, as in TorchRL), cuda[:N] or auto (cuda if available).
        batch_size: ``[num_envs]``; one of the two is enough, both must agree.
        goal_bias: probability that a reset uses the task goal (a draw of the task's goal distribution if it
            has one, ``Task.sample_goals``); otherwise a non-penetrating goal is drawn uniformly from the
            task's state bounds (as the planner's goal sampling).
        goal_fn: ``(n, generator) -> [n, nq + nv]`` goal states for n resetting worlds; replaces the
            task's goals and ``goal_bias`` (a hook for goal distributions defined outside the task).
        start_noise: perturbations of each episode's start (``StartNoise``), applied on top of the task's start
            (its start distribution's draw, or the nominal start); None: no perturbation.
        nominal_start: every episode starts from the task's nominal start (``start``), not from draws of its
            ``start_distribution`` (a task without one: no difference).
        out_of_range: ``clamp`` (actions outside [-1, 1] are executed clamped, with a warning the first time) or
            ``raise``.
        seed: seed of the env's random generator (goals and starts).
        backend: simulator backend, ``warp``, ``mujoco`` (CPU) or ``auto`` (``jacta_warp.backends``).
    """

    def __init__(
        self,
        task: Task | str,
        num_envs: int | None = None,
        device: str | torch.device | None = None,
        *,
        batch_size: torch.Size | tuple[int, ...] | list[int] | int | None = None,
        goal_bias: float = 1.0,
        goal_fn: Callable[[int, torch.Generator], torch.Tensor] | None = None,
        start_noise: StartNoise | None = None,
        nominal_start: bool = False,
        out_of_range: Literal["clamp", "raise"] = "clamp",
        seed: int = 0,
        backend: str = "auto",
    ):
        num_envs = _num_envs(num_envs, batch_size)
        seed = as_seed(seed, "JactaEnv: seed", TORCH_SEED_LIMIT)
        if out_of_range not in ("clamp", "raise"):
            raise ValueError(f"out_of_range must be 'clamp' or 'raise', got {out_of_range!r}")
        if isinstance(goal_bias, bool) or not isinstance(goal_bias, numbers.Real) or not 0.0 <= goal_bias <= 1.0:
            raise ValueError(f"JactaEnv: goal_bias is a probability in [0, 1], got {goal_bias!r}")
        if start_noise is not None and not isinstance(start_noise, StartNoise):
            raise TypeError(f"JactaEnv: start_noise must be a StartNoise (jacta_rl.starts), got {start_noise!r}")
        device = torch.device("cpu") if device is None else resolve_device(device)
        warn_many_cpu_threads("a JactaEnv", device, stacklevel=4)  # past TorchRL's EnvBase metaclass
        super().__init__(device=device, batch_size=torch.Size([num_envs]))
        task = as_task(task)
        self.start_noise = start_noise if start_noise is not None else StartNoise()
        self.nominal_start = nominal_start
        self.goal_fn = goal_fn
        self.out_of_range = out_of_range
        self.task = task.to(device)
        self.num_envs = num_envs
        self.goal_bias = float(goal_bias)
        self.sim = make_sim(self.task, num_envs, device, backend, max_action_steps=1)
        self._goals = (
            GoalSampler(self.task, num_envs, 16, 1e-3, device, backend) if goal_bias < 1.0 and goal_fn is None else None
        )
        self._generator = torch.Generator(device).manual_seed(seed)
        self._seed = seed
        n_state = task.nq + task.nv
        self._alpha = self.task.action_magnitude
        self._step_count = torch.zeros(num_envs, dtype=torch.int64, device=device)
        self._goal = torch.zeros(num_envs, n_state, device=device)
        self._start_distance = torch.ones(num_envs, device=device)
        batch = (num_envs,)
        self._warned_clamp = False
        self.observation_spec = Composite(
            observation=Unbounded(shape=(*batch, n_state), device=device),
            goal=Unbounded(shape=(*batch, n_state), device=device),
            shape=batch,
            device=device,
        )
        self.action_spec = Bounded(-1.0, 1.0, shape=(*batch, task.nu), device=device, dtype=ACTION_DTYPE)
        self.reward_spec = Unbounded(shape=(*batch, 1), device=device)
        done = Categorical(2, shape=(*batch, 1), dtype=torch.bool, device=device)
        self.done_spec = Composite(
            done=done.clone(),
            terminated=done.clone(),
            truncated=done.clone(),
            invalid=done.clone(),
            shape=batch,
            device=device,
        )

    # ------------------------------------------------------------------------- helpers
    def _observation(self) -> torch.Tensor:
        return torch.cat((self.sim.qpos, self.sim.qvel), dim=-1).clone()

    @property
    def generator(self) -> torch.Generator:
        """The env's random generator (goals and starts); training checkpoints save its state."""
        return self._generator

    def rewind(self) -> None:
        """Restart the random stream at the last seed (the constructor's or ``set_seed``'s): the next resets draw
        the same starts and goals as the first after it (a fixed evaluation set)."""
        self._generator.manual_seed(self._seed)

    @property
    def start_distance(self) -> torch.Tensor:
        """[N] d(s_0, s_g) of each world's current episode (the Eq. 1 denominator)."""
        return self._start_distance.clone()

    def distance_to_goal(self, observation: torch.Tensor) -> torch.Tensor:
        """[N] d(s, s_g) of observations [N, nq + nv] to each world's current goal."""
        nq = self.task.nq
        goal = self._goal
        return weighted_distance(self.task, observation[:, :nq], observation[:, nq:], goal[:, :nq], goal[:, nq:])

    def _new_goals(self) -> torch.Tensor:
        """[N, nq + nv] episode goals: those of ``goal_fn`` if given; else the task's goals (``Task.sample_goals``:
        draws of its goal distribution, as the planner's trees get, or the nominal goal), replaced by a sampled
        goal with probability 1 - goal_bias."""
        if self.goal_fn is not None:
            goals = torch.as_tensor(self.goal_fn(self.num_envs, self._generator))
            expected = (self.num_envs, self.task.nq + self.task.nv)
            if tuple(goals.shape) != expected:
                raise ValueError(f"goal_fn returned goals of shape {tuple(goals.shape)}, expected {expected}")
            goals = goals.to(self.device, torch.float32)
            if not goals.isfinite().all():  # every reward would be -1, unsaid
                raise ValueError("goal_fn returned a non-finite goal")
            return goals
        task_goal = self.task.sample_goals(self.num_envs, self._generator)
        if self._goals is None:
            return torch.cat(task_goal, dim=-1)
        qpos, qvel = self._goals.sample(self.goal_bias, self._generator, task_goal)
        return torch.cat((qpos, qvel), dim=-1)

    def _new_starts(self) -> TensorDictBase:
        """[N] episode start states (before ``start_noise``): draws of the task's start distribution
        (``Task.sample_starts``, from the env's generator; none drawn without one) or the nominal start."""
        if self.nominal_start:
            return start_state(self.task, self.num_envs, self.device)
        return state_at(self.task, *self.task.sample_starts(self.num_envs, self._generator))

    # ------------------------------------------------------------------------- EnvBase
    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        reset = tensordict.get("_reset", None) if tensordict is not None else None
        mask = torch.ones(self.num_envs, dtype=torch.bool, device=self.device) if reset is None else reset.view(-1)
        start = perturb_start(self.task, self._new_starts(), self.start_noise, self._generator)
        current = self.sim.get_state()
        state = start.apply(lambda new, old: torch.where(mask.view(-1, *[1] * (new.dim() - 1)), new, old), current)
        self.sim.set_state(state)
        self._goal = torch.where(mask[:, None], self._new_goals(), self._goal)
        self._step_count = torch.where(mask, 0, self._step_count)
        observation = self._observation()
        distance = self.distance_to_goal(observation).clamp_min(1e-9)
        self._start_distance = torch.where(mask, distance, self._start_distance)
        false = torch.zeros(self.num_envs, 1, dtype=torch.bool, device=self.device)
        return TensorDict(
            {
                "observation": observation,
                "goal": self._goal.clone(),
                "invalid": false.clone(),
                "done": false.clone(),
                "terminated": false.clone(),
                "truncated": false.clone(),
            },
            batch_size=self.batch_size,
            device=self.device,
        )

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        requested = tensordict.get("action", None)
        if requested is None:
            raise KeyError(
                f"JactaEnv.step: the input has no 'action' entry ([{self.num_envs}, {self.task.nu}] in [-1, 1])"
            )
        if not isinstance(requested, torch.Tensor) or requested.dtype == torch.bool or requested.is_complex():
            what = requested.dtype if isinstance(requested, torch.Tensor) else type(requested).__name__
            raise TypeError(f"JactaEnv.step: the action must be a real-valued tensor in [-1, 1], got {what}")
        requested = requested.to(self.action_spec.dtype)  # float64, integer: executed as the spec's
        finite = requested.isfinite().all(-1)
        if self.out_of_range == "raise" and (requested[finite].abs() > 1.0).any():
            worst = float(requested[finite].abs().max())
            raise ValueError(f"JactaEnv.step: an action lies outside [-1, 1] (|a| = {worst:g}; out_of_range='raise')")
        if not self._warned_clamp and bool((requested.abs() > 1.0).any()):  # one host sync per step until warned
            self._warned_clamp = True
            warnings.warn(
                f"JactaEnv.step: an action outside [-1, 1] (|a| = {float(requested.abs().max()):g}) is executed "
                "clamped, and the rollout keeps the policy's action (the env leaves its input as it is); "
                "jacta_rl.transforms.replay_transform stores the executed one in a replay buffer. Keep the policy in "
                "range (a tanh output) or pass out_of_range='raise' to refuse such actions. Warned once per env",
                stacklevel=2,
            )
        executed = requested.clamp(-1.0, 1.0)
        out = self.sim.rollout(self.sim.get_state(), executed * self._alpha, 1, k_max=1)
        self.sim.set_state(out.select("qpos", "qvel", "act", "setpoint"))
        self._step_count = self._step_count + 1
        observation = self._observation()
        success = (self.distance_to_goal(observation) / self._start_distance <= self.task.spec.success_threshold)[
            :, None
        ]
        invalid = (~out["valid"] | ~finite)[:, None]
        truncated = (self._step_count >= self.task.horizon)[:, None] & ~invalid
        return TensorDict(
            {
                "observation": observation,
                "goal": self._goal.clone(),
                "reward": torch.where(success & ~invalid, SUCCESS_REWARD, -1.0),
                "invalid": invalid,
                "done": truncated | invalid,
                "terminated": invalid,
                "truncated": truncated,
            },
            batch_size=self.batch_size,
            device=self.device,
        )

    def _set_seed(self, seed: int | None) -> None:
        if seed is not None:
            seed = as_seed(seed, "JactaEnv: seed", TORCH_SEED_LIMIT)
            self._generator.manual_seed(seed)
            self._seed = seed


def _num_envs(num_envs: int | None, batch_size) -> int:
    """The world count from ``num_envs`` and/or a one-dimensional ``batch_size`` (default 1)."""
    if batch_size is None:
        n = 1 if num_envs is None else num_envs
    else:
        size = torch.Size([batch_size] if isinstance(batch_size, int) else batch_size)
        if len(size) != 1:
            raise ValueError(f"JactaEnv: batch_size must be one-dimensional [num_envs], got {list(size)}")
        if num_envs is not None and num_envs != size[0]:
            raise ValueError(f"JactaEnv: num_envs={num_envs} and batch_size={list(size)} disagree")
        n = size[0]
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"JactaEnv: num_envs must be an integer >= 1, got {n!r}")
    return n
