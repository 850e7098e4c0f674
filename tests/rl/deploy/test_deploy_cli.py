"""The command line: the dry run's report, and every refusal as one line with exit code 2 and nothing on disk
(on main a missing or broken --checkpoint, a wrong password, a foreign certificate, an unreachable robot
and a missing terminal were tracebacks, and refusals exited 1)."""

from __future__ import annotations

import io
import json
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
import torch
from conftest import WITHOUT_SPOT_EXTRA, run_python

from jacta_rl.deploy import cli
from jacta_rl.deploy.cli import deploy, main
from jacta_rl.train import TrainConfig, Trainer
from jacta_warp.task import load_task

from .fake_robot import FAST, TASK, robot_args, start_fake

REPO = Path(__file__).parents[3]


def refused(argv: list[str], capsys: pytest.CaptureFixture) -> str:
    """Run the command, expect exit code 2 and return its one line on stderr."""
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("jacta-deploy-spot: ") and "\n" not in err and "Traceback" not in err, err
    return err


def test_dry_run_drives_the_twin_and_reports_the_stream(run_dir: Path, tmp_path: Path):
    out = tmp_path / "report"
    summary = deploy(["--checkpoint", str(run_dir), "--out", str(out), *FAST])
    assert summary["completed"] and summary["mode"] == "dry_run" and summary["actions"] == 2
    assert summary["goal_distance_ratio"] is not None and isinstance(summary["success"], bool)
    assert summary["goal_distance_ratio_measured"] == "after the last tick"
    assert summary["safe_stop"] == {} and summary["safe_stop_confirmed"]
    stream = json.loads((out / "stream.json").read_text())["spot"]
    assert stream["joints"] == list(load_task(TASK).spec.robot_joints)
    messages = stream["messages"]
    assert len(messages) == summary["planned_ticks"] == summary["ticks_sent"]
    kp = np.array(messages[-1]["k_q_p"])
    np.testing.assert_allclose(messages[0]["k_q_p"], kp / 20, rtol=1e-6)  # ramp 0.2 s at 100 Hz
    assert {m["phase"] for m in messages} == {"ramp", "move", "policy", "hold"}
    assert all(m["end_time_ahead_s"] == 0.1 and m["velocity_safety_limit"] == 3.0 for m in messages)
    assert json.loads((out / "summary.json").read_text())["held_joints"][0]["joints"][0] == "fl.hx"
    assert sorted(p.name for p in out.iterdir()) == ["stream.json", "summary.json"]  # no temporary files left


@pytest.mark.parametrize(
    ("rate", "message"),
    [
        (
            "250",
            "--rate-hz 250: the twin (the dry run, --object-source sim) steps whole physics steps of 0.005 s, so "
            "each tick must last a whole number of them: give one of 200, 100, 50, 40, 25, ... Hz",
        ),
        ("125", "--rate-hz 125: the twin"),
        ("333", "rate 333.0 Hz is not a whole number of ticks per 0.4 s action"),
    ],
)
def test_a_rate_the_twin_cannot_step_is_refused_before_anything_runs(
    run_dir: Path, tmp_path: Path, capsys, rate, message
):
    """The joint-control API allows up to 333 Hz; the twin steps its 5 ms physics whole, so a dry run goes to 200 Hz."""
    out = tmp_path / "report"
    assert main(["--checkpoint", str(run_dir), "--out", str(out), "--rate-hz", rate]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err and not out.exists(), err


def test_a_dry_run_at_the_twins_fastest_rate_runs(run_dir: Path, tmp_path: Path):
    summary = deploy(["--checkpoint", str(run_dir), "--out", str(tmp_path / "report"), "--rate-hz", "200", *FAST])
    assert summary["completed"] and summary["ticks_sent"] == summary["planned_ticks"]


def test_the_console_script_is_the_command():
    scripts = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts["jacta-deploy-spot"] == "jacta_rl.deploy.cli:main"


# ----------------------------------------------------------------------------- checkpoints
@pytest.fixture(scope="module")
def broken(run_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Variants of the good checkpoint, one folder each."""
    root = tmp_path_factory.mktemp("broken")
    state = torch.load(run_dir / "checkpoint.pt", weights_only=False)

    def save(name: str, value) -> None:
        (root / name).mkdir()
        if isinstance(value, bytes):
            (root / name / "checkpoint.pt").write_bytes(value)
        else:
            torch.save(value, root / name / "checkpoint.pt")

    save("garbage", b"not a checkpoint")
    save("no_nq", {**state, "task": {k: v for k, v in state["task"].items() if k != "nq"}})
    save("no_actor", {k: v for k, v in state.items() if k != "actor"})
    first = next(k for k, v in state["actor"].items() if v.ndim == 2)
    save("sizes", {**state, "actor": {**state["actor"], first: state["actor"][first][:, :-1]}})
    save("joints", {**state, "task": {**state["task"], "robot_joints": state["task"]["robot_joints"][::-1]}})
    save("task", {**state, "task": {**state["task"], "task": "no_such_task"}})
    # metadata and weights of the wrong type were tracebacks (TypeError, AttributeError, numpy's UFuncNoLoopError)
    save("joints_type", {**state, "task": {**state["task"], "robot_joints": 5}})
    save("task_type", {**state, "task": {**state["task"], "task": None}})
    save("magnitude_type", {**state, "task": {**state["task"], "action_magnitude": "big"}})
    save("actor_type", {**state, "actor": [1, 2]})
    # ran: took the robot to its start pose before the watchdog stopped the first action
    save("actor_nan", {**state, "actor": {k: v.clone().fill_(float("nan")) for k, v in state["actor"].items()}})
    return root


@pytest.mark.parametrize(
    ("name", "message"),
    [
        ("missing", "--checkpoint: no checkpoint at"),
        ("garbage", "--checkpoint: cannot read checkpoint"),
        ("no_nq", "lacks task metadata ['nq']"),
        ("no_actor", "has no actor weights"),
        ("sizes", "actor weights do not fit nq + nv"),
        ("joints", "robot_joints"),
        ("task", "was trained on task 'no_such_task'"),
        ("joints_type", "task metadata robot_joints 5 is not a list of names"),
        ("task_type", "task metadata task None is not a task name"),
        ("magnitude_type", "task metadata action_magnitude 'big' is not 7 finite numbers"),
        ("actor_type", "the actor weights are not a state dict of tensors"),
        ("actor_nan", "non-finite actor weights"),
    ],
)
def test_a_bad_checkpoint_is_one_line(name: str, message: str, broken: Path, tmp_path: Path, capsys):
    out = tmp_path / "out"
    err = refused(["--checkpoint", str(broken / name), "--out", str(out)], capsys)
    assert message in err
    assert not out.exists() and not (broken / name / "deploy").exists()


def test_a_checkpoint_of_another_robot_is_refused(tmp_path: Path, capsys):
    other = Trainer("box_push", TrainConfig(epochs=1, device="cpu", rollouts=1, eval_episodes=1), tmp_path / "bp")
    other.save(tmp_path / "bp" / "checkpoint.pt")
    assert "'pusher_x' is not a Spot joint" in refused(["--checkpoint", str(tmp_path / "bp")], capsys)


# ----------------------------------------------------------------------------- report folder
def test_an_existing_report_folder_is_refused(run_dir: Path, tmp_path: Path, capsys):
    (tmp_path / "file").write_text("x")
    assert "is not an empty folder" in refused(["--checkpoint", str(run_dir), "--out", str(tmp_path / "file")], capsys)
    (tmp_path / "used").mkdir()
    (tmp_path / "used" / "summary.json").write_text("{}")
    assert "is not an empty folder" in refused(["--checkpoint", str(run_dir), "--out", str(tmp_path / "used")], capsys)
    assert (tmp_path / "used" / "summary.json").read_text() == "{}"
    (tmp_path / "file2").write_text("x")
    under_a_file = str(tmp_path / "file2" / "report")
    assert "is not a writable folder" in refused(["--checkpoint", str(run_dir), "--out", under_a_file], capsys)


# ----------------------------------------------------------------------------- the robot refuses, or is not there
def test_login_certificate_and_network_failures_are_one_line(
    run_dir: Path, tmp_path: Path, credentials, monkeypatch, capsys
):
    robot = start_fake(tmp_path / "certs")
    out = tmp_path / "out"
    try:
        monkeypatch.setenv("BOSDYN_CLIENT_PASSWORD", "wrong")
        assert "login refused: wrong username or password" in refused(robot_args(run_dir, robot, out), capsys)
        monkeypatch.setenv("BOSDYN_CLIENT_PASSWORD", "password")
        from jacta_rl.deploy.testing import make_certificates  # the fake (and bosdyn) are there: robot started

        foreign = make_certificates(tmp_path / "other")[0]
        args = robot_args(run_dir, robot, out)
        args[args.index("--robot-cert") + 1] = str(foreign)
        assert "TLS handshake failed" in refused(args, capsys)
        args[args.index("--robot-cert") + 1] = str(tmp_path / "absent.pem")
        assert "absent.pem: no such file" in refused(args, capsys)
        args = robot_args(run_dir, robot, out)
        args[args.index("--port") + 1] = "1"  # nothing listens there
        assert "login: cannot reach the robot" in refused(args, capsys)
        assert "lease acquired" not in robot.events()
    finally:
        robot.shutdown()
    assert not out.exists()


def test_no_terminal_for_the_password_prompt(run_dir: Path, fake, tmp_path: Path, monkeypatch, capsys):
    monkeypatch.delenv("BOSDYN_CLIENT_PASSWORD")
    monkeypatch.setattr(sys, "stdin", io.StringIO(""))
    err = refused(robot_args(run_dir, fake, tmp_path / "out"), capsys)
    assert (
        "no terminal to ask for the robot's credentials: set BOSDYN_CLIENT_USERNAME and BOSDYN_CLIENT_PASSWORD" in err
    )
    assert fake.events() == []


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [({"arm": False}, "does not have"), ({"estop_endpoint": False}, "no E-stop endpoint"), ({}, "is E-stopped")],
)
def test_robot_mismatches_are_refused_before_the_lease(
    run_dir: Path, tmp_path: Path, credentials, capsys, kwargs, message
):
    robot = start_fake(tmp_path / "certs", **kwargs)
    if not kwargs:
        robot.estop()
    try:
        assert message in refused(robot_args(run_dir, robot, tmp_path / "out"), capsys)
        assert "lease acquired" not in robot.events()
    finally:
        robot.shutdown()
    assert not (tmp_path / "out").exists()


def test_execute_needs_a_hostname(run_dir: Path, capsys):
    assert "--execute needs --hostname" in refused(["--checkpoint", str(run_dir), "--execute"], capsys)


def test_without_bosdyn_the_dry_run_works_and_execute_names_the_extra(run_dir: Path, tmp_path: Path):
    """bosdyn-client is the optional ``spot`` extra: jacta_rl and the dry run must not need it."""
    script = f"""{WITHOUT_SPOT_EXTRA}
import runpy
import jacta_rl, jacta_rl.deploy.cli, jacta_rl.deploy.spot_link
from jacta_rl.deploy.cli import main
assert main(["--checkpoint", {str(run_dir)!r}, "--hostname", "h", "--execute"]) == 2
sys.argv = ["deploy_spot.py", "--checkpoint", {str(run_dir)!r}, "--out", {str(tmp_path / "dry")!r},
            "--actions", "1", "--gain-ramp-s", "0.05"]
runpy.run_path({str(REPO / "tools" / "deploy_spot.py")!r}, run_name="__main__")
"""
    result = run_python(script)
    assert result.returncode == 0, result.stderr[-2000:]
    assert "jacta-deploy-spot: --execute needs bosdyn-client: pip install 'jacta-warp[spot]'" in result.stderr
    assert json.loads((tmp_path / "dry" / "summary.json").read_text())["completed"]


def test_ctrl_c_before_the_loop_exits_130_and_writes_nothing(run_dir: Path, fake, tmp_path: Path, monkeypatch, capsys):
    def interrupted() -> tuple[str, str]:
        raise KeyboardInterrupt  # Ctrl-C at the password prompt

    monkeypatch.setattr(cli, "credentials", interrupted)
    assert main(robot_args(run_dir, fake, tmp_path / "out")) == 130
    assert "interrupted before the control loop" in capsys.readouterr().err
    assert fake.events() == [] and not (tmp_path / "out").exists()


def test_a_take_over_that_fails_after_the_lease_writes_what_was_undone(run_dir: Path, tmp_path: Path, credentials):
    robot = start_fake(tmp_path / "certs", fail_power_on=True)
    try:
        assert main(robot_args(run_dir, robot, tmp_path / "out")) == 1
        events = robot.events()
    finally:
        robot.shutdown()
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert not summary["completed"] and not summary["success"] and summary["ticks_sent"] == 0
    assert summary["stop_reason"].startswith("take-over failed: ") and "power on" in summary["stop_reason"]
    assert summary["safe_stop"]["spot"]["lease"] == "returned" and summary["safe_stop_confirmed"]
    assert "power on failed" in events and events[-1] == "lease returned"
