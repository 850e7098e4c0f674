"""A command's exit code is the one it reports: a Ctrl-C after its last line, while the interpreter shuts down
(seconds under load), ended jacta-plan, jacta-train and jacta-deploy-spot by SIGINT instead (a parent saw -2 in
place of 130, 0 or 1)."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import run_python

TESTS = Path(__file__).resolve().parents[1]
ROOT = TESTS.parent

CHILD = """
import importlib, os, signal, sys
sys.path.insert(0, {tests!r})
import fault_injection
signal.signal(signal.SIGINT, signal.default_int_handler)  # as a terminal starts it, also from a background job
if {point!r}:
    fault_injection.install({point!r}, signal.SIGINT)  # the first Ctrl-C, mid-run
sys.argv = [{module!r}, *{args!r}]
code = importlib.import_module({module!r}).main()  # as the console script calls it
os.kill(os.getpid(), signal.SIGINT)  # Ctrl-C again, after the command's last line
sys.exit(code)
"""


PLAN = ["task=box_push", "device=cpu", "max_nodes=400", "capacity=400", "render=false", "quiet=true"]
TRAIN = ["task=box_push", "device=cpu", "epochs=2", "cycles=1", "rollouts=1", "updates=1", "eval_episodes=1"]


@pytest.mark.parametrize(
    ("module", "point", "args", "code"),
    [
        ("jacta_warp.cli.plan", "tick=2", PLAN, 130),
        ("jacta_rl.cli", "saved=1", [*TRAIN, "quiet=true"], 130),
        ("jacta_rl.deploy.cli", "", ["--actions", "1", "--gain-ramp-s", "0.2"], 0),  # a dry run
    ],
)
def test_a_ctrl_c_after_the_last_line_leaves_the_exit_code(
    tmp_path: Path, module: str, point: str, args: list[str], code: int
) -> None:
    out = tmp_path / "out"
    if module == "jacta_rl.deploy.cli":  # of an untrained Spot checkpoint
        from jacta_rl.train import TrainConfig, Trainer

        run = tmp_path / "train"
        config = TrainConfig(epochs=1, device="cpu", rollouts=1, eval_episodes=1)
        Trainer("spot_box_grasp", config, run).save(run / "checkpoint.pt")
        args = ["--checkpoint", str(run), "--out", str(out), *args]
    else:
        args = [*args, f"out={out}"]
    child = CHILD.format(tests=str(TESTS), point=point, module=module, args=args)
    done = run_python(child, env={"PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"})
    assert done.returncode == code, done.stderr[-2000:]
    assert "Traceback" not in done.stderr and out.is_dir(), done.stderr[-2000:]
