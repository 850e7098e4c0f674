"""Command-line entry points (``jacta-plan`` here; ``jacta-train`` in jacta_rl.cli)."""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Any

from jacta_warp import distributed
from jacta_warp.config import ConfigError, parse_value
from jacta_warp.errors import RunFailed
from jacta_warp.interrupt import EXIT_INTERRUPTED, Interrupted, ignore_stop_signals, sigterm_raises


def pop_flag(overrides: dict[str, Any], key: str, default: bool) -> bool:
    """Remove command-line-only key ``key`` from ``overrides`` and return it; only true or false is accepted."""
    return parse_value(bool, overrides.pop(key, default), "command line", key)


def run_cli(program: str, run: Callable[[list[str]], object], argv: list[str] | None = None) -> int:
    """Exit code of ``run(argv)`` (default ``sys.argv[1:]``): 0, or 2 after one error line naming
    ``program`` (and the rank under torchrun) for bad configuration or input, or 1 after one line for a run
    that could not produce a valid result (``RunFailed``) or whose files failed it (an ``OSError``: a full disk,
    a read-only folder; its writes go through temporary files, so nothing half-written is left), or 130 after
    one line when SIGINT or SIGTERM stopped it (``Interrupted`` says where its work is). Run as the command
    (``argv`` None), it then ignores stop signals (``ignore_stop_signals``), so the code is the one it exits with."""
    label = f"{program}{distributed.launched_rank_label()}"
    try:
        with sigterm_raises():
            run(list(sys.argv[1:] if argv is None else argv))
        code, line = 0, ""
    except (ConfigError, ValueError) as err:
        code, line = 2, f"{label}: error: {err}"
    except RunFailed as err:
        code, line = 1, f"{label}: failed: {err}"
    except OSError as err:  # the disk or folder failed the run (full, read-only, removed): say which file
        code, line = 1, f"{label}: failed: cannot write or read: {err}"
    except Interrupted as stop:
        code, line = EXIT_INTERRUPTED, str(stop)
    except KeyboardInterrupt:
        code, line = EXIT_INTERRUPTED, f"{label}: interrupted"
    if argv is None:
        ignore_stop_signals()
    if line:
        print(line, file=sys.stderr)
    return code
