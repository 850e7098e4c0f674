"""``jacta-train task=<name> [key=value ...]``: DDPG with planner demonstrations.

Defaults come from ``configs/train.yaml``; keys are those of ``TrainConfig`` (jacta_rl/train.py)
plus ``out=<dir>`` (default runs/train/<task>_<UTC time>), ``resume=<checkpoint.pt>`` and
``quiet=<bool>``. The run folder gets checkpoint.pt, metrics.csv, summary.json and
learning_curve.png.

Under ``torchrun --nproc-per-node N`` (one host) the N processes are data-parallel learners on
cuda:LOCAL_RANK (or the CPU): each collects its own episodes (seed ``distributed.rank_seed``) into its
own replay buffer, gradients are averaged over the ranks before every optimiser step and the input
normaliser sees every rank's transitions, so all ranks hold the same networks; rank 0 evaluates,
logs, checkpoints and writes the run folder. ``rollouts`` is per rank, so a cycle adds N x rollouts
episodes; ``env_steps`` counts all ranks.
"""

from __future__ import annotations

import datetime as dt
import sys
from pathlib import Path

from jacta_rl.plots import plot_learning_curve
from jacta_rl.train import TrainConfig, Trainer, write_summary
from jacta_warp import distributed
from jacta_warp.cli import pop_flag, run_cli
from jacta_warp.config import ConfigError, parse, read_yaml_mapping
from jacta_warp.planner.config import CONFIGS_DIR, parse_overrides
from jacta_warp.sim import warp_quietly


def run(argv: list[str]) -> Trainer:
    overrides = parse_overrides(argv)
    task = overrides.pop("task", None)
    if not task:
        raise ConfigError("command line", "task", "missing: use jacta-train task=<name> [key=value ...]")
    out = overrides.pop("out", None)
    resume = overrides.pop("resume", None)
    quiet = pop_flag(overrides, "quiet", False)
    warp_quietly()
    path = CONFIGS_DIR / "train.yaml"
    defaults = read_yaml_mapping(path) if path.is_file() else {}
    config = parse(TrainConfig, {**defaults, **overrides}, f"{path} + command line")
    stamp = dt.datetime.now(dt.UTC).strftime("%Y%m%d_%H%M%S")
    with distributed.process_group(config.device):
        trainer = Trainer(str(task), config, Path(out or f"runs/train/{task}_{stamp}"))
        if resume:
            trainer.load(Path(resume))
        trainer.train(progress_bar=not quiet and distributed.is_main())
        if not distributed.is_main():
            return trainer
    write_summary(trainer)
    plot_learning_curve(trainer.history, trainer.out / "learning_curve.png", title=f"{task} ({trainer.device})")
    last = trainer.history[-1] if trainer.history else {}
    print(
        f"jacta-train: {task}: epoch {trainer.epoch}, success {last.get('success_rate', 0.0):.2f}, "
        f"{trainer.env_steps} env steps. Run folder: {trainer.out}"
    )
    return trainer


def main(argv: list[str] | None = None) -> int:
    return run_cli("jacta-train", run, argv)


if __name__ == "__main__":
    sys.exit(main())
