"""Every safety setting, the rate, --actions and --port are checked finite and in range before the tool loads
or connects anything (on main, a NaN --max-joint-speed sent NaN joint commands to the robot, --actions 0
drove the full horizon and --velocity-limit nan went out in every message)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from jacta_rl.deploy.cli import main
from jacta_rl.deploy.settings import Safety, safety_problems

BAD_SETTINGS = [
    *[("max-joint-speed", v) for v in ("nan", "inf", "-1", "0", "3.5")],  # 3.5 > --velocity-limit 3
    *[("velocity-limit", v) for v in ("nan", "inf", "-1", "0", "11")],
    *[("move-speed", v) for v in ("nan", "-1", "0", "1.5")],  # 1.5 > --max-joint-speed 1
    *[("rate-hz", v) for v in ("nan", "inf", "-100", "0", "500")],
    *[("gain-ramp-s", v) for v in ("nan", "inf", "-1", "0", "0.001", "61")],
    *[("command-horizon-s", v) for v in ("nan", "0", "-1", "0.005", "10")],
    *[("state-timeout-s", v) for v in ("nan", "0", "inf", "2")],
    *[("object-timeout-s", v) for v in ("nan", "-1", "0")],
    *[("limit-margin", v) for v in ("nan", "-1", "0.6")],
    *[("estop-poll-s", v) for v in ("nan", "0", "5")],
]


def test_defaults_are_in_range():
    assert safety_problems(Safety(), 100.0) == []
    assert safety_problems(Safety(limit_margin=0.0, gain_ramp_s=0.01, command_horizon_s=1.0), 100.0) == []


@pytest.mark.parametrize(("flag", "value"), BAD_SETTINGS)
def test_a_bad_setting_is_named(flag: str, value: str):
    name = flag.replace("-", "_")
    rate = float(value) if name == "rate_hz" else 100.0
    safety = Safety() if name == "rate_hz" else dataclasses.replace(Safety(), **{name: float(value)})
    problems = safety_problems(safety, rate)
    assert len(problems) >= 1 and problems[0].startswith(f"--{flag} ")


@pytest.mark.parametrize(
    ("flag", "value"),
    [("max-joint-speed", "nan"), ("velocity-limit", "nan"), ("rate-hz", "0"), ("gain-ramp-s", "-1"),
     ("command-horizon-s", "inf"), ("actions", "0"), ("actions", "-1"), ("port", "0"), ("port", "70000"),
     ("object-source", "udp://host"), ("object-source", "bogus")],
)  # fmt: skip
def test_refused_before_connecting_with_one_line_and_exit_2(
    flag: str, value: str, run_dir: Path, fake, tmp_path: Path, capsys: pytest.CaptureFixture
):
    args = ["--checkpoint", str(run_dir), "--hostname", "127.0.0.1", "--port", str(fake.port)]
    args += ["--robot-cert", str(fake.ca_path), "--execute", "--out", str(tmp_path / "out"), f"--{flag}={value}"]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("jacta-deploy-spot: ") and f"--{flag} " in err and "\n" not in err
    assert fake.events() == [] and not fake.state.messages  # not even a login
    assert not (tmp_path / "out").exists()


def test_a_bad_hostname_port_is_an_argument_error(run_dir: Path, capsys: pytest.CaptureFixture):
    with pytest.raises(SystemExit) as exit_:
        main(["--checkpoint", str(run_dir), "--hostname", "spot1=host:99999", "--execute"])
    assert exit_.value.code == 2 and "port '99999' is not a whole number in 1..65535" in capsys.readouterr().err
