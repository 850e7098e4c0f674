"""Command-line entry points (``jacta-plan`` here; ``jacta-train`` in jacta_rl.cli)."""

from __future__ import annotations

import sys
from collections.abc import Callable

from jacta_warp import distributed
from jacta_warp.config import ConfigError


def run_cli(program: str, run: Callable[[list[str]], object], argv: list[str] | None = None) -> int:
    """Exit code of ``run(argv)`` (default ``sys.argv[1:]``): 0, or 2 after one error line naming
    ``program`` (and the rank under torchrun) for bad configuration or input."""
    try:
        run(list(sys.argv[1:] if argv is None else argv))
    except (ConfigError, ValueError) as err:
        print(f"{program}{distributed.launched_rank_label()}: error: {err}", file=sys.stderr)
        return 2
    return 0
