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
