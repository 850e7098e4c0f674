"""PlannerCollector: planner demonstrations served as a TorchRL collector.

It yields batches of demonstration episodes [episodes_per_batch, horizon] with exactly the keys and
shapes of ``JactaEnv`` policy rollouts (``jacta_rl.buffers.TRANSITION_KEYS``), so a training script
can extend one replay buffer from it and from TorchRL's own ``Collector`` alike, or swap either for
a collector of its own.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Iterator
from pathlib import Path

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.collectors import BaseCollector

from jacta_rl.buffers import TRANSITION_KEYS, demo_episodes
from jacta_warp.planner.demos import load_demos


class PlannerCollector(BaseCollector):
    """Random demonstration episodes, ``episodes_per_batch`` per batch, ``total_batches`` batches (-1: endless).

    Args:
        demos: a folder written by jacta-plan (``<run>/demos``) or a demo TensorDict [n, T] with ``mask``.
        horizon: the rollout horizon n_steps; demos are cut or padded to it (Appendix B).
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
    ):
        super().__init__()
        raw = load_demos(Path(demos)) if isinstance(demos, str | Path) else demos
        self.device = torch.device(device)
        self.episodes = demo_episodes(raw.to(self.device), horizon).select(*TRANSITION_KEYS)
        self.episodes_per_batch = episodes_per_batch
        self.total_batches = total_batches
        self.requested_frames_per_batch = episodes_per_batch * horizon
        self.total_frames = total_batches * self.requested_frames_per_batch if total_batches > 0 else -1
        self.trajs_per_batch = None  # BaseCollector.__iter__: yield our batches as they are
        self.replay_write_mode = None
        self._generator = torch.Generator(self.device).manual_seed(seed)
        self._batches = 0

    def iterator(self) -> Iterator[TensorDictBase]:
        n = self.episodes.batch_size[0]
        while self.total_batches < 0 or self._batches < self.total_batches:
            pick = torch.randint(0, n, (self.episodes_per_batch,), generator=self._generator, device=self.device)
            self._batches += 1
            yield self.episodes[pick].clone()

    def shutdown(self, timeout: float | None = None, close_env: bool = True, raise_on_error: bool = True) -> None:
        """Nothing to release: the demonstrations live in memory."""

    def set_seed(self, seed: int, static_seed: bool = False) -> int:
        self._generator.manual_seed(seed)
        return seed

    def state_dict(self) -> OrderedDict:
        return OrderedDict(generator=self._generator.get_state(), batches=self._batches)

    def load_state_dict(self, state_dict: OrderedDict) -> None:
        self._generator.set_state(state_dict["generator"])
        self._batches = int(state_dict["batches"])


class MixingCollector(BaseCollector):
    """Interleaves online episodes and planner demonstrations by a ``DemoSchedule``, batch by batch.

    Each batch holds ``episodes`` episodes [episodes, horizon]: first the demonstrations the schedule
    asks for (given the epoch and success rate last passed to ``set_progress``), then the first
    episodes of the next online batch. The online source is any iterable of [>= episodes, horizon]
    batches with ``TRANSITION_KEYS`` (TorchRL's ``Collector`` over a ``JactaEnv`` of ``episodes``
    worlds, or a generator of env rollouts); it is not advanced when a batch is all demonstrations.
    """

    def __init__(
        self,
        online,
        planner: PlannerCollector | None,
        schedule,
        episodes: int,
        horizon: int,
        total_batches: int = -1,
    ):
        super().__init__()
        self.online = online
        self.planner = planner
        self.schedule = schedule
        self.episodes = episodes
        self.total_batches = total_batches
        self.requested_frames_per_batch = episodes * horizon
        self.total_frames = total_batches * self.requested_frames_per_batch if total_batches > 0 else -1
        self.trajs_per_batch = None
        self.replay_write_mode = None
        self.epoch, self.success_rate = 0, 0.0
        self.last_demo_count = 0
        self._batches = 0
        self._cycle = 0

    def set_progress(self, epoch: int, success_rate: float) -> None:
        """The training epoch and the latest eval success rate (they drive the schedule)."""
        if epoch != self.epoch:
            self._cycle = 0
        self.epoch, self.success_rate = epoch, success_rate

    def iterator(self) -> Iterator[TensorDictBase]:
        online = iter(self.online)
        demos = iter(self.planner) if self.planner is not None else None
        while self.total_batches < 0 or self._batches < self.total_batches:
            n_demo = 0
            if demos is not None:
                n_demo = self.schedule.demo_count(self.episodes, self.epoch, self.success_rate, self._cycle)
            parts = [next(demos)[:n_demo]] if n_demo else []
            if n_demo < self.episodes:
                parts.append(next(online)[: self.episodes - n_demo].select(*TRANSITION_KEYS))
            self.last_demo_count = n_demo
            self._batches += 1
            self._cycle += 1
            yield torch.cat(parts) if len(parts) > 1 else parts[0]

    def shutdown(self, timeout: float | None = None, close_env: bool = True, raise_on_error: bool = True) -> None:
        for source in (self.online, self.planner):
            if isinstance(source, BaseCollector):
                source.shutdown(timeout=timeout, close_env=close_env, raise_on_error=raise_on_error)

    def set_seed(self, seed: int, static_seed: bool = False) -> int:
        if self.planner is not None:
            self.planner.set_seed(seed)
        return seed

    def state_dict(self) -> OrderedDict:
        planner = self.planner.state_dict() if self.planner is not None else None
        return OrderedDict(planner=planner, batches=self._batches, cycle=self._cycle, epoch=self.epoch)

    def load_state_dict(self, state_dict: OrderedDict) -> None:
        if self.planner is not None and state_dict["planner"] is not None:
            self.planner.load_state_dict(state_dict["planner"])
        self._batches, self._cycle, self.epoch = state_dict["batches"], state_dict["cycle"], state_dict["epoch"]
