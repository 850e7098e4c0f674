"""JactaEnv: a TorchRL ``EnvBase`` of ``num_envs`` goal-conditioned worlds of one task.

One env step is one base action step (``task.action_time_step``, 0.4 s) with the planner's
first-order-hold position control, so a policy transition means what a demonstration transition
means. Keys, batch [num_envs]:

    observation  [N, nq + nv]  state s = (qpos, qvel)
    goal         [N, nq + nv]  goal state s_g of the episode
    action       [N, nu]       in [-1, 1], scaled by the task's α_max to a relative position command
    reward       [N, 1]        Eq. 1: 0 if d(s', s_g) / d(s_0, s_g) <= ε else -1
    success      [N, 1]        the reward condition holds
    done/terminated/truncated [N, 1]: truncated at the task horizon n_steps; terminated when the
                               simulation of a world became invalid (non-finite or out of bounds)

Resets honour TorchRL's ``"_reset"`` mask: only the masked worlds get a new start and goal.
"""

from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from jacta_warp.backends import make_sim
from jacta_warp.planner.goals import GoalSampler
from jacta_warp.planner.rewards import weighted_distance
from jacta_warp.simulator import resolve_device, start_state
from jacta_warp.task import Task, load_task


class JactaEnv(EnvBase):
    """Goal-conditioned batched env over a simulator of either backend.

    Args:
        task: a Task or a task name.
        num_envs: number of parallel worlds.
        device: cpu, cuda or auto.
        goal_bias: probability that a reset uses the task goal (a draw of the task's goal distribution if it
            has one); otherwise a non-penetrating goal is drawn uniformly from the task's state bounds (as the
            planner's goal sampling).
        seed: seed of the env's random generator.
        backend: simulator backend, ``warp``, ``mujoco`` (CPU) or ``auto`` (``jacta_warp.backends``).
    """

    def __init__(
        self,
        task: Task | str,
        num_envs: int = 1,
        device: str | torch.device | None = None,
        *,
        goal_bias: float = 1.0,
        seed: int = 0,
        backend: str = "auto",
    ):
        device = resolve_device(device)
        super().__init__(device=device, batch_size=torch.Size([num_envs]))
        task = load_task(task) if isinstance(task, str) else task
        self.task = task.to(device)
        self.num_envs = num_envs
        self.goal_bias = goal_bias
        self.sim = make_sim(self.task, num_envs, device, backend, max_action_steps=1)
        self._goals = GoalSampler(self.task, num_envs, 16, 1e-3, device, backend) if goal_bias < 1.0 else None
        self._generator = torch.Generator(device).manual_seed(seed)
        n_state = task.nq + task.nv
        self._alpha = self.task.action_magnitude
        self._step_count = torch.zeros(num_envs, dtype=torch.int64, device=device)
        self._goal = torch.zeros(num_envs, n_state, device=device)
        self._start_distance = torch.ones(num_envs, device=device)
        batch = (num_envs,)
        self.observation_spec = Composite(
            observation=Unbounded(shape=(*batch, n_state), device=device),
            goal=Unbounded(shape=(*batch, n_state), device=device),
            success=Categorical(2, shape=(*batch, 1), dtype=torch.bool, device=device),
            shape=batch,
            device=device,
        )
        self.action_spec = Bounded(-1.0, 1.0, shape=(*batch, task.nu), device=device)
        self.reward_spec = Unbounded(shape=(*batch, 1), device=device)
        done = Categorical(2, shape=(*batch, 1), dtype=torch.bool, device=device)
        self.done_spec = Composite(
            done=done.clone(), terminated=done.clone(), truncated=done.clone(), shape=batch, device=device
        )

    # ------------------------------------------------------------------------- helpers
    def _observation(self) -> torch.Tensor:
        return torch.cat((self.sim.qpos, self.sim.qvel), dim=-1).clone()

    @property
    def generator(self) -> torch.Generator:
        """The env's random generator (goals); training checkpoints save its state."""
        return self._generator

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
        """[N, nq + nv] episode goals: the task's goals (``Task.sample_goals``: draws of its goal distribution,
        as the planner's trees get, or the nominal goal), replaced by a sampled goal with probability 1 - goal_bias."""
        task_goal = self.task.sample_goals(self.num_envs, self._generator)
        if self._goals is None:
            return torch.cat(task_goal, dim=-1)
        qpos, qvel = self._goals.sample(self.goal_bias, self._generator, task_goal)
        return torch.cat((qpos, qvel), dim=-1)

    # ------------------------------------------------------------------------- EnvBase
    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        reset = tensordict.get("_reset", None) if tensordict is not None else None
        mask = torch.ones(self.num_envs, dtype=torch.bool, device=self.device) if reset is None else reset.view(-1)
        start = start_state(self.task, self.num_envs, self.device)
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
                "success": false.clone(),
                "done": false.clone(),
                "terminated": false.clone(),
                "truncated": false.clone(),
            },
            batch_size=self.batch_size,
            device=self.device,
        )

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get("action").clamp(-1.0, 1.0) * self._alpha
        out = self.sim.rollout(self.sim.get_state(), action, 1, k_max=1)
        self.sim.set_state(out.select("qpos", "qvel", "act", "setpoint"))
        self._step_count = self._step_count + 1
        observation = self._observation()
        success = (self.distance_to_goal(observation) / self._start_distance <= self.task.spec.success_threshold)[
            :, None
        ]
        invalid = ~out["valid"][:, None]
        truncated = (self._step_count >= self.task.horizon)[:, None] & ~invalid
        return TensorDict(
            {
                "observation": observation,
                "goal": self._goal.clone(),
                "success": success & ~invalid,
                "reward": torch.where(success & ~invalid, 0.0, -1.0),
                "done": truncated | invalid,
                "terminated": invalid,
                "truncated": truncated,
            },
            batch_size=self.batch_size,
            device=self.device,
        )

    def _set_seed(self, seed: int | None) -> None:
        if seed is not None:
            self._generator.manual_seed(seed)
