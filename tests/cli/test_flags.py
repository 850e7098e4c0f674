"""Command-line-only keys of jacta-plan and jacta-train: render= and quiet= take only true or false."""

from __future__ import annotations

import pytest

from jacta_rl.cli import main as train_main
from jacta_warp.cli.plan import main as plan_main

# tiny budgets, so a command that took the flag for true (bool("fals")) would finish in seconds, with exit 0
PLAN = ["task=box_push", "device=cpu", "n_trees=1", "batch_per_tree=1", "max_nodes=2", "capacity=2", "render=false"]
TRAIN = ["task=box_push", "device=cpu", "epochs=1", "cycles=1", "updates=1", "batch_size=4", "eval_episodes=1"]


@pytest.mark.parametrize(("main", "args"), [(plan_main, PLAN), (train_main, TRAIN)])
@pytest.mark.parametrize(("value", "shown"), [("fals", "'fals'"), ("2", "2"), ("0", "0")])
def test_a_flag_that_is_not_true_or_false_is_refused(main, args, value: str, shown: str, capsys, tmp_path) -> None:
    assert main([*args, f"quiet={value}", f"out={tmp_path}"]) == 2
    assert f"command line: quiet: expected true or false, got {shown}\n" in capsys.readouterr().err


def test_render_takes_only_true_or_false(capsys: pytest.CaptureFixture, tmp_path) -> None:
    assert plan_main([*PLAN[:-1], "render=no_thanks", "quiet=true", f"out={tmp_path}"]) == 2
    assert "command line: render: expected true or false, got 'no_thanks'" in capsys.readouterr().err
