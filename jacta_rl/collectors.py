"""PlannerCollector and MixingCollector: planner demonstrations served as TorchRL collectors.

``PlannerCollector`` yields batches of episodes [episodes, horizon] with the keys and shapes of TorchRL's
``Collector`` over a ``JactaEnv`` (``jacta_rl.buffers.ROLLOUT_KEYS`` plus ``("collector", "traj_ids")``
[episodes, horizon], one id per episode, counted from 0 by each collector), so a training script can extend one
replay buffer from both. Keys an env transform adds (``StepCounter``'s ``step_count``) are not in demo batches:
``jacta_rl.transforms.replay_transform`` keeps ``TRANSITION_KEYS`` of every batch, a buffer without it needs
``batch.select(*TRANSITION_KEYS)``. ``MixingCollector`` yields ``TRANSITION_KEYS`` and the trajectory ids.
Either can be swapped for a collector of the script's own. Demonstrations shorter than the horizon are padded
(``demo_episodes``): both count the real planner transitions beside the padded steps (``demo_transitions``).

As TorchRL collectors they take ``replay_buffer=`` (each batch is then written into that buffer, flat, and the
iterator yields ``None``), expose ``requested_frames_per_batch`` (transitions per batch) and ``frames_per_batch``
(steps per episode row, as ``Collector`` counts them per env), seed with ``set_seed`` and take
``update_policy_weights_()`` (the planner has no policy; the mixer passes it on to its online source). Sizes are
integers >= 1 (``total_batches``: -1 for endless batches).
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Iterator
from pathlib import Path

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.collectors import BaseCollector

from jacta_rl.buffers import TRANSITION_KEYS, checked_count, demo_episodes, demo_lengths
from jacta_warp.planner.demos import load_demos

TRAJ_IDS = ("collector", "traj_ids")
"""Episode id of every step, as TorchRL collectors write it."""


class _EpisodeCollector(BaseCollector):
    """What both collectors share: frame bookkeeping, trajectory ids and the replay-buffer mode."""

    def _setup(self, episodes: int, horizon: int, total_batches: int, replay_buffer) -> None:
        """Frame bookkeeping; episodes and horizon must be integers >= 1, total_batches >= 1 or -1 (endless)."""
        name = type(self).__name__
        episodes = checked_count(episodes, f"{name}: episodes per batch")
        horizon = checked_count(horizon, f"{name}: horizon")
        if checked_count(total_batches, f"{name}: total_batches", low=-1) == 0:
            raise ValueError(f"{name}: total_batches must be >= 1, or -1 for endless batches, got 0")
        self.horizon = horizon
        self.total_batches = total_batches
        self.requested_frames_per_batch = episodes * horizon
        self.frames_per_batch = horizon  # as TorchRL's Collector: steps of each batch row (env batch element)
        self.total_frames = total_batches * self.requested_frames_per_batch if total_batches > 0 else -1
        self.replay_buffer = replay_buffer
        self.trajs_per_batch = None  # BaseCollector.__iter__: yield our batches as they are
        self.replay_write_mode = None
        self._batches = 0
        self._traj = 0

    def _emit(self, batch: TensorDictBase) -> TensorDictBase | None:
        """Number the episodes of ``batch`` [n, horizon]; write it to the replay buffer (then None) or return it."""
        n = batch.batch_size[0]
        ids = torch.arange(self._traj, self._traj + n, device=batch.device)
        batch.set(TRAJ_IDS, ids[:, None].expand(n, self.horizon).clone())
        self._traj += n
        self._batches += 1
        if self.replay_buffer is None:
            return batch
        self.replay_buffer.extend(batch.reshape(-1))
        return None

    def _more(self) -> bool:
        return self.total_batches < 0 or self._batches < self.total_batches

    def _counters(self) -> dict:
        return {"batches": self._batches, "traj": self._traj}

    def _load_counters(self, state: dict) -> None:
        self._batches, self._traj = int(state["batches"]), int(state.get("traj", 0))


class PlannerCollector(_EpisodeCollector):
    """Random demonstration episodes, ``episodes_per_batch`` per batch, ``total_batches`` batches (-1: endless).

    Args:
        demos: a folder written by jacta-plan (``<run>/demos``) or a demo TensorDict [n, T] with ``mask``.
        horizon: the rollout horizon n_steps; demos are cut or padded to it (Appendix B).
        replay_buffer: if given, every batch is written into it (flat) and the iterator yields ``None``.
    """

    def __init__(
        self,
        demos: str | Path | TensorDict,
        horizon: int,
        episodes_per_batch: int,
        total_batches: int = -1,
        *,
        seed: int = 0,
        device: str | torch.device = "cpu",
        replay_buffer=None,
    ):
        super().__init__()
        self._setup(episodes_per_batch, horizon, total_batches, replay_buffer)
        raw = load_demos(Path(demos)) if isinstance(demos, str | Path) else demos
        self.device = torch.device(device)
        self.episodes = demo_episodes(raw.to(self.device), horizon)
        self.lengths = demo_lengths(raw.to(self.device), horizon)
        """[n] real (planner) transitions of each episode; the rest of its horizon is padding."""
        self.episodes_per_batch = episodes_per_batch
        self.demo_transitions = 0
        """Real (planner) transitions of every batch yielded, padding excluded."""
        self.last_demo_transitions = torch.zeros(episodes_per_batch, dtype=torch.int64, device=self.device)
        """[episodes_per_batch] real transitions of each episode of the last batch."""
        self._generator = torch.Generator(self.device).manual_seed(seed)

    def iterator(self) -> Iterator[TensorDictBase | None]:
        n = self.episodes.batch_size[0]
        while self._more():
            pick = torch.randint(0, n, (self.episodes_per_batch,), generator=self._generator, device=self.device)
            self.last_demo_transitions = self.lengths[pick]
            self.demo_transitions += int(self.last_demo_transitions.sum())
            yield self._emit(self.episodes[pick].clone())

    def update_policy_weights_(self, *args, **kwargs) -> None:
        """Nothing to update: demonstrations come from the planner, not from a policy."""

    def shutdown(self, timeout: float | None = None, close_env: bool = True, raise_on_error: bool = True) -> None:
        """Nothing to release: the demonstrations live in memory."""

    def set_seed(self, seed: int, static_seed: bool = False) -> int:
        self._generator.manual_seed(seed)
        return seed

    def state_dict(self) -> OrderedDict:
        return OrderedDict(
            generator=self._generator.get_state(), demo_transitions=self.demo_transitions, **self._counters()
        )

    def load_state_dict(self, state_dict: OrderedDict) -> None:
        self._generator.set_state(state_dict["generator"])
        self.demo_transitions = int(state_dict.get("demo_transitions", 0))
        self._load_counters(state_dict)


class MixingCollector(_EpisodeCollector):
    """Interleaves online episodes and planner demonstrations by a ``DemoSchedule``, batch by batch.

    Each batch holds ``episodes`` episodes [episodes, horizon]: first the demonstrations the schedule
    asks for (given the epoch and success rate last passed to ``set_progress``), then online episodes.
    The online source is any iterable of [..., horizon] batches with ``TRANSITION_KEYS``, whose leading dims
    (k >= 1 episodes in all) are flattened: TorchRL's ``Collector`` over a ``JactaEnv`` ([N, horizon]) or over a
    ``SerialEnv`` / ``ParallelEnv`` of them ([workers, N, horizon]), or a generator of env rollouts. No simulated
    episode is dropped: online episodes a batch does not take wait for the next one (at most k - 1 wait), and the
    source is advanced only when they do not suffice, so every batch is full. ``online_frames`` counts every env
    step the source yielded (also those still waiting), ``demo_frames`` the demonstration steps served (horizon per
    episode, padding included) and ``demo_transitions`` the real planner transitions among them. The iterator ends
    when the online source does, or after ``total_batches`` batches.
    """

    def __init__(
        self,
        online,
        planner: PlannerCollector | None,
        schedule,
        episodes: int,
        horizon: int,
        total_batches: int = -1,
        *,
        replay_buffer=None,
        device: str | torch.device | None = None,
    ):
        super().__init__()
        self.device = None if device is None else torch.device(device)
        """Where episodes restored by ``load_state_dict`` go (None: the CPU)."""
        self.online = online
        self.planner = planner
        self.schedule = schedule
        self.episodes = episodes
        self._setup(episodes, horizon, total_batches, replay_buffer)
        self.epoch, self.success_rate = 0, 0.0
        self.last_demo_count = 0
        self.online_frames = 0
        self.demo_frames = 0
        self.demo_transitions = 0
        self._cycle = 0
        self._waiting: TensorDictBase | None = None
        """Online episodes [w, horizon] simulated but not yet served."""

    def set_progress(self, epoch: int, success_rate: float) -> None:
        """The training epoch and the latest eval success rate (they drive the schedule)."""
        if epoch != self.epoch:
            self._cycle = 0
        self.epoch, self.success_rate = epoch, success_rate

    @property
    def waiting_episodes(self) -> int:
        """Online episodes simulated and counted in ``online_frames`` but not yet served."""
        return 0 if self._waiting is None else self._waiting.batch_size[0]

    def _take_online(self, online: Iterator, need: int) -> TensorDictBase | None:
        """``need`` online episodes, drawing batches from the source while the waiting ones are too few;
        None if the source ends first."""
        while self.waiting_episodes < need:
            batch = next(online, None)
            if batch is None:
                return None
            if batch.batch_dims < 2 or batch.batch_size[-1] != self.horizon or batch.numel() == 0:
                raise ValueError(
                    f"MixingCollector: online batches must be whole episodes [..., horizon={self.horizon}], "
                    f"got batch size {tuple(batch.batch_size)}"
                )
            self.online_frames += batch.numel()
            # env batch dims flattened: a Collector over SerialEnv / ParallelEnv of JactaEnvs yields [workers, N, T]
            batch = batch.select(*TRANSITION_KEYS).reshape(-1, self.horizon)
            self._waiting = batch if self._waiting is None else torch.cat((self._waiting.to(batch.device), batch))
        taken, rest = self._waiting[:need], self._waiting[need:]
        self._waiting = rest if rest.batch_size[0] else None
        return taken

    def iterator(self) -> Iterator[TensorDictBase | None]:
        online = iter(self.online)
        demos = iter(self.planner) if self.planner is not None else None
        while self._more():
            n_demo = 0
            if demos is not None:
                n_demo = self.schedule.demo_count(self.episodes, self.epoch, self.success_rate, self._cycle)
            parts = [next(demos)[:n_demo].select(*TRANSITION_KEYS)] if n_demo else []
            if n_demo:
                self.demo_transitions += int(self.planner.last_demo_transitions[:n_demo].sum())
            if n_demo < self.episodes:
                taken = self._take_online(online, self.episodes - n_demo)
                if taken is None:
                    return
                parts.append(taken)
            self.last_demo_count = n_demo
            self.demo_frames += n_demo * self.horizon
            self._cycle += 1
            yield self._emit(torch.cat(parts) if len(parts) > 1 else parts[0])

    def update_policy_weights_(self, *args, **kwargs) -> None:
        """Passed on to the online source when it is a collector (the planner has no policy)."""
        update = getattr(self.online, "update_policy_weights_", None)
        if update is not None:
            update(*args, **kwargs)

    def shutdown(self, timeout: float | None = None, close_env: bool = True, raise_on_error: bool = True) -> None:
        for source in (self.online, self.planner):
            if isinstance(source, BaseCollector):
                source.shutdown(timeout=timeout, close_env=close_env, raise_on_error=raise_on_error)

    def set_seed(self, seed: int, static_seed: bool = False) -> int:
        """Seeds the planner and, when it has ``set_seed``, the online source; returns the online source's
        next seed (TorchRL's convention) or ``seed``."""
        if self.planner is not None:
            self.planner.set_seed(seed)
        set_online = getattr(self.online, "set_seed", None)
        return set_online(seed, static_seed=static_seed) if set_online is not None else seed

    def state_dict(self) -> OrderedDict:
        planner = self.planner.state_dict() if self.planner is not None else None
        waiting = None if self._waiting is None else self._waiting.cpu().flatten_keys(".").to_dict()
        return OrderedDict(
            planner=planner,
            cycle=self._cycle,
            epoch=self.epoch,
            online_frames=self.online_frames,
            demo_frames=self.demo_frames,
            demo_transitions=self.demo_transitions,
            waiting=waiting,
            **self._counters(),
        )

    def load_state_dict(self, state_dict: OrderedDict) -> None:
        if self.planner is not None and state_dict["planner"] is not None:
            self.planner.load_state_dict(state_dict["planner"])
        self._load_counters(state_dict)
        self._cycle, self.epoch = state_dict["cycle"], state_dict["epoch"]
        self.online_frames = int(state_dict.get("online_frames", 0))
        self.demo_frames = int(state_dict.get("demo_frames", 0))
        self.demo_transitions = int(state_dict.get("demo_transitions", 0))
        waiting = state_dict.get("waiting")
        self._waiting = None
        if waiting:
            n = next(iter(waiting.values())).shape[0]
            restored = TensorDict(waiting, batch_size=[n, self.horizon]).unflatten_keys(".")
            self._waiting = restored.to(self.device) if self.device is not None else restored
