"""Command-line-only keys of jacta-plan and jacta-train: render= and quiet= take only true or false."""

from __future__ import annotations

import pytest

from jacta_rl.cli import main as train_main
from jacta_warp.cli.plan import main as plan_main


@pytest.mark.parametrize("main", [plan_main, train_main])
@pytest.mark.parametrize(("value", "shown"), [("fals", "'fals'"), ("2", "2"), ("0", "0")])
def test_a_flag_that_is_not_true_or_false_is_refused(
    main, value: str, shown: str, capsys: pytest.CaptureFixture
) -> None:
    assert main(["task=box_push", "device=cpu", f"quiet={value}"]) == 2
    assert f"command line: quiet: expected true or false, got {shown}\n" in capsys.readouterr().err


def test_render_takes_only_true_or_false(capsys: pytest.CaptureFixture) -> None:
    assert plan_main(["task=box_push", "device=cpu", "render=no_thanks"]) == 2
    assert "command line: render: expected true or false, got 'no_thanks'" in capsys.readouterr().err
