"""``jacta-train task=<name> [key=value ...]``: DDPG with planner demonstrations.

Defaults come from ``configs/train.yaml``; keys are those of ``TrainConfig`` (jacta_rl/train.py)
plus ``recipe=<name>`` (``configs/train_<name>.yaml`` laid over the defaults, e.g. ``recipe=wide``),
``out=<dir>`` (default: the folder of resume=, else runs/train/<task>_<UTC time>),
``resume=<run folder or its checkpoint.pt>`` (continues exactly, with the checkpoint's configuration;
keys given here override it; refused when it leaves no epoch to train, unless it completes an unfinished
run in place), ``overwrite=<bool>`` (replace a run already in out=; default false
refuses such a folder) and ``quiet=<bool>``. The run folder (``jacta_warp.run_folder``: lock,
overwrite rule, commit marker) gets checkpoint.pt, metrics.csv, tensorboard/, learning_curve.png,
run.json and, written last, summary.json. SIGINT or SIGTERM stops training where it is, with the last
epoch's checkpoint in place (exit code 130).

Under ``torchrun --nproc-per-node N`` (one host) the N processes are data-parallel learners on
cuda:LOCAL_RANK (or the CPU): each collects its own episodes (seed ``distributed.rank_seed``) into its
own replay buffer, gradients are averaged over the ranks before every optimiser step and the input
normaliser sees every rank's transitions, so all ranks hold the same networks; rank 0 evaluates,
logs, checkpoints and writes the run folder. ``rollouts`` is per rank, so a cycle adds N x rollouts
episodes; ``env_steps`` counts all ranks.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import shlex
import sys
from pathlib import Path

from jacta_rl.plots import plot_learning_curve
from jacta_rl.train import TrainConfig, Trainer, checkpoint_config, run_summary
from jacta_warp import distributed
from jacta_warp.cli import pop_flag, run_cli
from jacta_warp.config import ConfigError, parse, read_yaml_mapping
from jacta_warp.interrupt import Interrupted
from jacta_warp.planner.config import CONFIGS_DIR, PATH_KEYS, parse_overrides
from jacta_warp.run_folder import RunFolder, RunFolderError, RunKind, open_on_main, same_folder
from jacta_warp.sim import warp_quietly

TRAIN_RUN = RunKind("jacta-train", outputs=("checkpoint.pt", "metrics.csv", "tensorboard", "learning_curve.png"))
CONTINUED = ("checkpoint.pt", "metrics.csv", "tensorboard")
"""What a run continued in place keeps (metrics.csv is rewritten from the checkpoint's history)."""


def recipes() -> list[str]:
    """The recipe names ``recipe=`` takes: ``configs/train_<name>.yaml``."""
    return sorted(p.stem.removeprefix("train_") for p in CONFIGS_DIR.glob("train_*.yaml"))


def recipe_keys(name: object) -> tuple[dict, Path | None]:
    """``recipe=<name>``: the keys of ``configs/train_<name>.yaml``, laid over configs/train.yaml (keys on the command
    line, and a resumed checkpoint's, override them); None: no recipe."""
    if name is None:
        return {}, None
    if not isinstance(name, str) or name not in recipes():
        raise ConfigError("command line", "recipe", f"unknown recipe {name!r}; known: {', '.join(recipes())}")
    path = CONFIGS_DIR / f"train_{name}.yaml"
    return read_yaml_mapping(path), path


def checkpoint_file(resume: Path) -> Path:
    """``resume=``: a checkpoint file, or a run folder holding ``checkpoint.pt``."""
    path = resume / "checkpoint.pt" if resume.is_dir() else resume
    if not path.is_file():
        where = f"{path} is missing" if resume.is_dir() else "no such file or folder"
        raise RunFolderError(f"resume={resume}: no checkpoint ({where})")
    return path


def check_something_to_train(trainer: Trainer, checkpoint: Path, completes: bool) -> None:
    """A resume whose checkpoint leaves no epoch to train is refused (``ValueError``), unless it ``completes`` an
    unfinished run in place (one killed after its last checkpoint: the resume writes the rest)."""
    idle = trainer.nothing_to_train()
    if idle is not None and not completes:
        raise ValueError(f"resume={checkpoint}: nothing to train: {idle}")


def interrupted_message(task: str, trainer: Trainer | None, out: Path) -> str:
    """The one line printed when training is stopped: which checkpoint is in place and how to go on."""
    checkpoint = out / "checkpoint.pt"
    if not checkpoint.is_file():
        return f"jacta-train: interrupted before a checkpoint was saved in {out}; nothing to continue"
    epoch = trainer.saved_epoch if trainer is not None else None
    where = f"checkpoint of epoch {epoch}" if epoch is not None else "checkpoint"
    during = f" in epoch {trainer.epoch + 1}" if trainer is not None else ""
    command = shlex.join(["jacta-train", f"task={task}", f"resume={out}"])
    return f"jacta-train: interrupted{during}; {where} in {checkpoint}; continue with: {command}"


@dataclasses.dataclass(frozen=True)
class TrainCommand:
    """A checked ``jacta-train`` command line: the configuration validated, the run folder and flags resolved."""

    task: str
    config: TrainConfig
    out_dir: Path
    checkpoint: Path | None
    """The ``resume=`` checkpoint file, or None."""
    overwrite: bool
    quiet: bool


def parse_command(argv: list[str]) -> TrainCommand:
    """What ``jacta-train argv`` asks for, without running it (a ``resume=`` checkpoint's configuration is read,
    nothing is written); ``ConfigError`` or ``ValueError`` names a bad argument."""
    overrides = parse_overrides(argv, PATH_KEYS)
    task = overrides.pop("task", None)
    if not task:
        raise ConfigError("command line", "task", "missing: use jacta-train task=<name> [key=value ...]")
    out = overrides.pop("out", None)
    resume = overrides.pop("resume", None)
    overwrite = pop_flag(overrides, "overwrite", False)
    quiet = pop_flag(overrides, "quiet", False)
    checkpoint = checkpoint_file(Path(str(resume))) if resume else None
    saved = checkpoint_config(checkpoint) if checkpoint else {}
    warp_quietly()
    path = CONFIGS_DIR / "train.yaml"
    defaults = read_yaml_mapping(path) if path.is_file() else {}
    recipe, recipe_path = recipe_keys(overrides.pop("recipe", None))
    files = " + ".join(str(p) for p in (path, recipe_path) if p is not None)
    source = f"{files} + {checkpoint}'s config + command line" if checkpoint else f"{files} + command line"
    config = parse(TrainConfig, {**defaults, **recipe, **saved, **overrides}, source)
    stamp = dt.datetime.now(dt.UTC).strftime("%Y%m%d_%H%M%S")
    out_dir = Path(out) if out else checkpoint.parent if checkpoint else Path(f"runs/train/{task}_{stamp}")
    return TrainCommand(str(task), config, out_dir, checkpoint, overwrite, quiet)


def run(argv: list[str]) -> Trainer:
    command = parse_command(argv)
    task, config, out_dir, checkpoint = command.task, command.config, command.out_dir, command.checkpoint
    overwrite, quiet = command.overwrite, command.quiet
    in_place = checkpoint is not None and same_folder(out_dir, checkpoint.parent)
    main = distributed.is_main
    with distributed.process_group(config.device):
        folder = open_on_main(
            lambda: RunFolder.open(out_dir, TRAIN_RUN, overwrite=overwrite, resuming=in_place, task=str(task))
        )
        trainer = None
        try:
            trainer = Trainer(task, config, out_dir)
            if checkpoint:
                trainer.load(checkpoint)
                state = distributed.broadcast_object(folder.state if folder is not None else None)
                check_something_to_train(trainer, checkpoint, completes=in_place and state == "unfinished")
            if folder is not None:
                folder.begin(argv, keep=CONTINUED if in_place else (), task=str(task))
            trainer.train(progress_bar=not quiet and main())
            if folder is None:
                return trainer
            plot_learning_curve(trainer.history, out_dir / "learning_curve.png", title=f"{task} ({trainer.device})")
            folder.commit(run_summary(trainer))
        except KeyboardInterrupt:
            raise Interrupted(interrupted_message(task, trainer, out_dir) if main() else "") from None
        finally:
            if folder is not None:
                folder.close()
    last = trainer.history[-1] if trainer.history else {}
    alone = trainer.imitation_only
    il = f" (pre-trained π_IL alone: success {alone['success_rate']:.2f})" if alone else ""
    print(
        f"jacta-train: {task}: epoch {trainer.epoch}, success {last.get('success_rate', 0.0):.2f}{il}, "
        f"{trainer.env_steps} env steps. Run folder: {trainer.out}"
    )
    return trainer


def main(argv: list[str] | None = None) -> int:
    return run_cli("jacta-train", run, argv)


if __name__ == "__main__":
    sys.exit(main())
