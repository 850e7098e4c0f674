"""Errors the command-line tools report as one line (``jacta_warp.cli.run_cli``)."""

from __future__ import annotations


class RunFailed(RuntimeError):
    """A run that cannot produce a valid result (every node invalid, training diverged); exit code 1."""
