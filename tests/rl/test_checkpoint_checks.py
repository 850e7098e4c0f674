"""jacta-train resume= of a checkpoint that no run wrote: edited counters, a history that disagrees with them, config
values out of range, networks of other sizes, optimiser moments, generator and buffer states that do not fit. Each is
one line naming the file and the value, exit code 2, and no run folder; jacta-deploy-spot reports a network of other
sizes in the same words."""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

import pytest
import torch

from jacta_rl.cli import main
from jacta_rl.deploy.cli import main as deploy_main
from jacta_rl.train import TrainConfig, Trainer

ARGS = ["task=box_push", "device=cpu", "cycles=2", "rollouts=1", "updates=3", "batch_size=32", "eval_episodes=1"]
ARGS += ["quiet=true"]


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished two-epoch box_push run folder."""
    out = tmp_path_factory.mktemp("train") / "run"
    assert main([*ARGS, "epochs=2", f"out={out}"]) == 0
    return out


def other_task_actor(state: dict) -> None:
    """The actor of a box_push_2d trainer (other state and action sizes) in place of box_push's."""
    other = Trainer("box_push_2d", TrainConfig(device="cpu", rollouts=1, eval_episodes=1), Path("unused"))
    state["actor"] = other.actor.state_dict()


def bias_short(state: dict) -> None:
    bias = state["critic"]["module.mlp.8.bias"]
    state["critic"]["module.mlp.8.bias"] = bias[:-1]


EDITS: dict[str, tuple[Callable[[dict], None], str]] = {
    "epoch negative": (lambda s: s.update(epoch=-3), "checkpoint.pt: epoch: must be >= 0, got -3"),
    "epoch not a whole number": (lambda s: s.update(epoch=1.5), "checkpoint.pt: epoch: expected an integer, got 1.5"),
    "epoch behind its history": (
        lambda s: s.update(epoch=1),
        "checkpoint.pt: history holds 2 rows for epoch 1 (one row per epoch trained): not as saved",
    ),
    "history out of order": (
        lambda s: s["history"].reverse(),
        "checkpoint.pt: history[0]: epoch 2, expected 1: not as saved",
    ),
    "env_steps negative": (lambda s: s.update(env_steps=-1), "checkpoint.pt: env_steps: must be >= 0, got -1"),
    "env_steps disagree with the history": (
        lambda s: s.update(env_steps=s["env_steps"] + 1),
        "checkpoint.pt: env_steps 301, but its last epoch's row says 300",
    ),
    "a success rate beyond 1": (
        lambda s: s["history"][0].update(success_rate=2.0),
        "checkpoint.pt: history[0]: success_rate 2.0 is not a fraction in [0, 1]",
    ),
    "a NaN loss in the history": (
        lambda s: s["history"][1].update(loss_value=float("nan")),
        "checkpoint.pt: history[1]: loss_value nan is not a finite number",
    ),
    "a config value out of range, overridden on the command line": (
        lambda s: s["config"].update(cycles=-1),
        "checkpoint.pt's config: cycles: must be >= 1, got -1",
    ),
    "collector counter negative": (
        lambda s: s["collector"].update(batches=-2),
        "checkpoint.pt: collector: batches: must be >= 0, got -2",
    ),
    "optimiser step negative": (
        lambda s: s["critic_optim"]["state"][3].update(step=torch.tensor(-4.0)),
        "checkpoint.pt: critic_optim step -4.0 of parameter 3 is not a count of steps",
    ),
    "optimiser moment of another size": (
        lambda s: s["actor_optim"]["state"][4].update(exp_avg=torch.zeros(3)),
        "checkpoint.pt: actor_optim exp_avg of parameter 4 is [3], the parameter [256]",
    ),
    "generator state of another kind": (
        lambda s: s["random"].update(trainer=torch.zeros(10, dtype=torch.uint8)),
        "checkpoint.pt: random: trainer is not a state of a cpu generator",
    ),
    "replay buffer of another size": (
        lambda s: s["replay_buffer"].update(size=s["replay_buffer"]["size"] + 1),
        "checkpoint.pt: replay_buffer: observation is [300, 4], not 301 transitions",
    ),
    "one bias one element short": (
        bias_short,
        "checkpoint.pt: critic weights do not fit the networks of task box_push (nq + nv = 4, nu = 1): "
        "module.mlp.8.bias is [0] in the file, [1] in the network",
    ),
    "networks of another task's sizes": (
        other_task_actor,
        "checkpoint.pt: actor weights do not fit the networks of task box_push (nq + nv = 4, nu = 1): "
        "module.normalizer.mean is [8] in the file, [4] in the network",
    ),
}


@pytest.mark.parametrize("case", list(EDITS))
def test_a_checkpoint_no_run_wrote_is_refused_on_resume_in_one_line(
    finished: Path, tmp_path: Path, capsys, case: str
) -> None:
    edit, message = EDITS[case]
    state = torch.load(finished / "checkpoint.pt", weights_only=True)
    edit(state)
    checkpoint = tmp_path / "edited" / "checkpoint.pt"
    checkpoint.parent.mkdir()
    torch.save(state, checkpoint)
    capsys.readouterr()
    assert main([*ARGS, "epochs=4", "cycles=2", f"resume={checkpoint}", f"out={tmp_path / 'new'}"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert re.search(r"^jacta-train: error: .*" + re.escape(message), err), err
    assert str(checkpoint.parent) in err, "names the file"
    assert not (tmp_path / "new").exists(), "nothing was created"


def test_deployment_reports_a_network_of_other_sizes_as_resuming_does(finished: Path, tmp_path: Path, capsys) -> None:
    state = torch.load(finished / "checkpoint.pt", weights_only=True)
    state["actor"]["module.mlp.8.bias"] = state["actor"]["module.mlp.8.bias"][:0]
    checkpoint = tmp_path / "checkpoint.pt"
    torch.save(state, checkpoint)
    capsys.readouterr()
    assert main([*ARGS, "epochs=4", f"resume={checkpoint}", f"out={tmp_path / 'new'}"]) == 2
    trained = capsys.readouterr().err.strip()
    assert deploy_main(["--checkpoint", str(checkpoint)]) == 2
    deployed = capsys.readouterr().err.strip()
    what = "mlp.8.bias is [0] in the file, [1] in the network"
    assert trained.endswith(
        f"actor weights do not fit the networks of task box_push (nq + nv = 4, nu = 1): module.{what}"
    )
    assert (
        deployed
        == f"jacta-deploy-spot: --checkpoint: {checkpoint}: actor weights do not fit nq + nv = 4, nu = 1: {what}"
    )
