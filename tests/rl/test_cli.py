"""jacta-train run folders: locked while training, replaced only with overwrite=true, and bad folders
(out=, resume=, demos=) are one line and exit code 2, leaving no folder."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from jacta_rl.cli import TRAIN_RUN, main
from jacta_warp.run_folder import RunFolder

ARGS = ["task=box_push", "device=cpu", "epochs=1", "cycles=2", "rollouts=1", "updates=3", "batch_size=32"]
ARGS += ["eval_episodes=1", "quiet=true"]


def test_a_locked_folder_is_refused(tmp_path: Path, capsys) -> None:
    with RunFolder.open(tmp_path / "run", TRAIN_RUN):  # another process's lock would look the same
        assert main([*ARGS, f"out={tmp_path / 'run'}"]) == 2
    assert "is in use by jacta-train (pid" in capsys.readouterr().err


def test_a_finished_run_is_replaced_only_with_overwrite_and_wholly(tmp_path: Path, capsys) -> None:
    out = tmp_path / "run"
    assert main([*ARGS, f"out={out}"]) == 0
    first = json.loads((out / "summary.json").read_text())
    assert main([*ARGS, "seed=1", f"out={out}"]) == 2
    assert "holds a finished run: continue it with resume=" in capsys.readouterr().err
    assert main([*ARGS, "task=box_push_2d", f"out={out}"]) == 2  # resume= would be refused: not offered
    assert capsys.readouterr().err.strip() == (
        f"jacta-train: error: out={out} holds a finished run of task box_push, not box_push_2d: replace it with "
        "overwrite=true, or choose another out="
    )
    (out / "tensorboard" / "events.out.tfevents.0.stale").write_text("")  # the old run's scalars
    assert main([*ARGS, "seed=1", f"out={out}", "overwrite=true"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["config"]["seed"] == 1 and summary["run_id"] != first["run_id"]
    assert not (out / "tensorboard" / "events.out.tfevents.0.stale").exists()
    assert (out / "metrics.csv").read_text().count("\n") == 2


def bad_input(tmp_path: Path, case: str) -> tuple[list[str], str]:
    if case == "out is a file":
        (tmp_path / "file").write_text("x")
        return [f"out={tmp_path / 'file'}"], "is a file, not a folder"
    if case == "resume missing":
        return [f"resume={tmp_path / 'nope'}"], f"resume={tmp_path / 'nope'}: no checkpoint (no such file or folder)"
    if case == "resume a folder without checkpoint":
        (tmp_path / "empty").mkdir()
        return [f"resume={tmp_path / 'empty'}"], f"no checkpoint ({tmp_path / 'empty' / 'checkpoint.pt'} is missing)"
    if case == "resume a corrupt checkpoint":
        (tmp_path / "bad.pt").write_bytes(b"not a checkpoint")
        return [f"resume={tmp_path / 'bad.pt'}", f"out={tmp_path / 'new'}"], f"cannot read checkpoint {tmp_path}"
    if case in (
        "resume an empty file",
        "resume a text file",
        "resume random bytes",
        "resume a damaged pickle",
        "resume a truncated checkpoint",
    ):
        checkpoint = tmp_path / "bad.pt"
        if case == "resume an empty file":  # torch said EOFError(), and of text only a byte value ('101')
            checkpoint.write_bytes(b"")
            said = "the file is empty"
        elif case == "resume a text file":
            checkpoint.write_text("hello\n")
            said = "not a file torch.save wrote"
        elif case == "resume random bytes":  # both were "holds more than tensors and plain data"
            checkpoint.write_bytes(bytes(range(231, 256)) * 40)
            said = "not a file torch.save wrote"
        elif case == "resume a damaged pickle":
            checkpoint.write_bytes(b"\x80\x02garbage")
            said = "truncated or corrupt (byte 0x67 is no pickle operation)"
        else:
            torch.save({"version": 2}, checkpoint)
            checkpoint.write_bytes(checkpoint.read_bytes()[:200])
            said = "truncated or corrupt (PytorchStreamReader failed"
        return [f"resume={checkpoint}", f"out={tmp_path / 'new'}"], f"cannot read checkpoint {checkpoint}: {said}"
    if case == "resume a checkpoint with a foreign config":  # the error named only train.yaml and the command line
        torch.save({"config": {"zzz": 1}}, tmp_path / "other.pt")
        return [f"resume={tmp_path / 'other.pt'}", f"out={tmp_path / 'new'}"], f"{tmp_path / 'other.pt'}'s config"
    if case == "demos missing":
        return [f"demos={tmp_path / 'nope'}", f"out={tmp_path / 'new'}"], f"{tmp_path / 'nope'}: missing"
    assert case == "demos a run folder"
    (tmp_path / "plan" / "demos").mkdir(parents=True)
    (tmp_path / "plan" / "demos" / "task.json").write_text("{}")
    plan = tmp_path / "plan"
    return [
        f"demos={plan}",
        f"out={tmp_path / 'new'}",
    ], f"is a jacta-plan run folder: give its demonstrations, {plan}/demos"


@pytest.mark.parametrize(
    "case",
    [
        "out is a file",
        "resume missing",
        "resume a folder without checkpoint",
        "resume a corrupt checkpoint",
        "resume an empty file",
        "resume a text file",
        "resume random bytes",
        "resume a damaged pickle",
        "resume a truncated checkpoint",
        "resume a checkpoint with a foreign config",
        "demos missing",
        "demos a run folder",
    ],
)
def test_bad_folders_are_one_line_errors_and_leave_nothing(tmp_path: Path, capsys, case: str) -> None:
    args, message = bad_input(tmp_path, case)
    before = sorted(str(p) for p in tmp_path.rglob("*"))
    assert main([*ARGS, *args]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and message in err and "Traceback" not in err, err
    assert sorted(str(p) for p in tmp_path.rglob("*")) == before, "nothing was created or changed"


def test_a_folder_named_by_digits_is_a_folder(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)  # out=007 was the integer 7 to Path(): a traceback
    assert main([*ARGS, "out=007"]) == 0
    assert (tmp_path / "007" / "summary.json").is_file()
    assert main([*ARGS, "epochs=2", "resume=007"]) == 0
    assert json.loads((tmp_path / "007" / "summary.json").read_text())["history"][-1]["epoch"] == 2


def test_resuming_in_place_or_overwriting_keeps_the_users_files_and_deploy_reports(tmp_path: Path, capsys) -> None:
    """Only what runs of jacta-train wrote may go (the manifest in run.json): a user's notes and jacta-deploy-spot's
    reports under <run>/deploy/ stay, and a file of the user's in place of an output is refused, naming it."""
    from jacta_rl.deploy.cli import main as deploy_main

    out = tmp_path / "run"
    spot = ["task=spot_box_grasp", "device=cpu", "cycles=1", "rollouts=1", "updates=1", "batch_size=8"]
    spot += ["eval_episodes=1", "quiet=true"]
    assert main([*spot, "epochs=1", f"out={out}"]) == 0
    assert deploy_main(["--checkpoint", str(out), "--actions", "1", "--gain-ramp-s", "0.2"]) == 0  # a dry run
    (report,) = (out / "deploy").iterdir()
    reported = (report / "summary.json").read_text()
    (out / "user_notes.txt").write_text("mine")
    assert main([*spot, "epochs=2", f"resume={out}"]) == 0  # in place
    assert (out / "user_notes.txt").read_text() == "mine" and (report / "summary.json").read_text() == reported
    assert main([*spot, "epochs=1", f"out={out}", "overwrite=true"]) == 0
    assert (out / "user_notes.txt").read_text() == "mine" and (report / "summary.json").read_text() == reported
    assert json.loads((out / "summary.json").read_text())["history"][-1]["epoch"] == 1
    capsys.readouterr()
    # a run stopped before its learning curve leaves a manifest of what is on disk; the user then saves a plot there
    (out / "learning_curve.png").unlink()
    run = json.loads((out / "run.json").read_text())
    (out / "run.json").write_text(
        json.dumps({**run, "outputs": [n for n in run["outputs"] if n != "learning_curve.png"]})
    )
    (out / "learning_curve.png").write_text("the user's plot")
    assert main([*spot, "epochs=2", f"resume={out}"]) == 2
    err = capsys.readouterr().err
    assert "learning_curve.png was not written by jacta-train" in err and len(err.strip().splitlines()) == 1
    assert (out / "learning_curve.png").read_text() == "the user's plot"


def test_a_resume_with_nothing_to_train_is_refused_unless_it_completes_its_run(tmp_path: Path, capsys) -> None:
    """epochs=2 resume=<a checkpoint of epoch 6> out=<new> exited 0, trained nothing and wrote a summary of a run
    that never happened (no checkpoint.pt). A resume left with no epoch to train is refused, in one line and
    creating nothing, except in place in an unfinished run (one killed after its last checkpoint), which it
    completes."""
    out, new = tmp_path / "run", tmp_path / "new"
    assert main([*ARGS, "epochs=2", f"out={out}"]) == 0
    checkpoint = out / "checkpoint.pt"
    solved = tmp_path / "solved.pt"
    state = torch.load(checkpoint, weights_only=True)
    state["history"][-1]["success_rate"] = 1.0
    torch.save(state, solved)
    capsys.readouterr()
    for args, why in (
        (
            ["epochs=1", f"resume={out}", f"out={new}"],
            "it has trained 2 epoch(s) and epochs=1: raise epochs= to train on",
        ),
        ([f"resume={out}"], "it has trained 2 epoch(s) and epochs=2: raise epochs= to train on"),  # in place, finished
        (["epochs=5", f"resume={solved}", f"out={new}"], "its epoch 2 reached success rate 1.0, where training stops"),
    ):
        assert main([*ARGS[:1], "quiet=true", *args]) == 2
        resumed = solved if f"resume={solved}" in args else checkpoint
        assert capsys.readouterr().err.strip() == f"jacta-train: error: resume={resumed}: nothing to train: {why}"
        assert not new.exists()
    (out / "summary.json").unlink()  # as after a kill between the last checkpoint and the summary
    (out / "learning_curve.png").unlink()
    assert main([*ARGS[:1], "quiet=true", f"resume={out}"]) == 0
    assert (out / "learning_curve.png").is_file() and len(
        json.loads((out / "summary.json").read_text())["history"]
    ) == 2


def test_keys_given_on_resuming_are_the_ones_trained_with(tmp_path: Path) -> None:
    """The optimisers' learning rates and the loss's gamma live in the checkpoint too; restoring them silently
    undid actor_lr= / critic_lr= / gamma= given with resume= while the summary claimed the new values."""
    first, second = tmp_path / "first", tmp_path / "second"
    assert main([*ARGS, f"out={first}"]) == 0
    override = ["actor_lr=0.0003", "critic_lr=0.0002", "gamma=0.5"]
    assert main([*ARGS, "epochs=2", *override, f"resume={first}", f"out={second}"]) == 0
    state = torch.load(second / "checkpoint.pt", weights_only=True)
    assert [g["lr"] for g in state["actor_optim"]["param_groups"]] == [0.0003]
    assert [g["lr"] for g in state["critic_optim"]["param_groups"]] == [0.0002]
    assert float(state["target"]["_value_estimator.gamma"]) == 0.5
    config = json.loads((second / "summary.json").read_text())["config"]
    assert (config["actor_lr"], config["critic_lr"], config["gamma"]) == (0.0003, 0.0002, 0.5)


def test_a_recipe_lays_its_keys_under_the_command_line(tmp_path: Path, capsys) -> None:
    """recipe=wide takes configs/train_wide.yaml over the defaults; keys given on the command line still win."""
    out = tmp_path / "wide"
    assert main(["recipe=wide", *ARGS, f"out={out}"]) == 0
    config = json.loads((out / "summary.json").read_text())["config"]
    assert config["batch_size"] == 32 and config["rollouts"] == 1, "the command line's keys"
    assert config["updates"] == 3
    out = tmp_path / "wide_batch"
    assert main(["recipe=wide", *[a for a in ARGS if not a.startswith("batch_size")], f"out={out}"]) == 0
    assert json.loads((out / "summary.json").read_text())["config"]["batch_size"] == 2048, "the recipe's key"
    assert main(["recipe=huge", *ARGS, f"out={tmp_path / 'huge'}"]) == 2
    assert "unknown recipe 'huge'; known: paper, wide" in capsys.readouterr().err
    assert not (tmp_path / "huge").exists()
