"""Ctrl-C and SIGTERM for long runs: stop at a safe point, say where the work is, exit 130.

``run_cli`` turns SIGTERM into ``KeyboardInterrupt`` (as Python does for SIGINT), so a terminated
run unwinds like one stopped by Ctrl-C. Inside ``StopRequest`` SIGINT and SIGTERM only set a flag
that the run polls at its safe points (the planner: after each tick); Ctrl-C pressed again, more
than ``SECOND_CTRL_C_AFTER`` seconds after the first signal, raises ``KeyboardInterrupt`` at once.
Nothing else does: ``torchrun`` forwards a terminal's Ctrl-C to its workers (which got it from the
terminal too) and sends SIGTERM after it, ``timeout`` sends SIGTERM, and the run should still save
its work. A command reports an interruption by raising ``Interrupted`` with the one line the user sees.
``SafeStop`` serves a run whose stop must not itself be stopped (jacta-deploy-spot's safe stop of a robot), and
``ignore_stop_signals`` keeps a command's exit code once it has said its last line.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
import time
from collections.abc import Iterator

EXIT_INTERRUPTED = 130
"""128 + SIGINT, the shell's code for a command stopped by Ctrl-C."""

_SIGNALS = (signal.SIGINT, signal.SIGTERM)
SECOND_CTRL_C_AFTER = 1.0
"""s: a SIGINT this soon after the first stop signal is the same Ctrl-C (forwarded by a launcher)."""


class Interrupted(Exception):
    """A run stopped by SIGINT or SIGTERM; ``str`` is the line to print (where its work is, how to go on),
    empty on ranks that print nothing."""


def _in_main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


def _raise_keyboard_interrupt(signum: int, frame) -> None:
    raise KeyboardInterrupt(signal.Signals(signum).name)


@contextlib.contextmanager
def sigterm_raises() -> Iterator[None]:
    """Within the block SIGTERM raises ``KeyboardInterrupt`` (main thread only; elsewhere a no-op)."""
    if not _in_main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise_keyboard_interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


class StopRequest(contextlib.AbstractContextManager):
    """``with StopRequest() as stop:``: SIGINT or SIGTERM sets ``stop.requested``; a SIGINT more than
    ``SECOND_CTRL_C_AFTER`` s after the first signal raises ``KeyboardInterrupt``. Signals ignored on
    entry stay ignored; outside the main thread signals cannot be caught and ``requested`` stays False."""

    def __init__(self) -> None:
        self.requested = False
        self._first: float | None = None
        self._previous: dict[int, object] = {}

    def _handle(self, signum: int, frame) -> None:
        now = time.monotonic()
        if self._first is None:
            self._first, self.requested = now, True
        elif signum == signal.SIGINT and now - self._first > SECOND_CTRL_C_AFTER:
            raise KeyboardInterrupt(signal.Signals(signum).name)

    def __enter__(self) -> StopRequest:
        if _in_main_thread():  # a signal the process was started to ignore (a background job's SIGINT) stays so
            caught = [sig for sig in _SIGNALS if signal.getsignal(sig) is not signal.SIG_IGN]
            self._previous = {sig: signal.signal(sig, self._handle) for sig in caught}
        return self

    def __exit__(self, *exc) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous = {}


def ignore_stop_signals() -> None:
    """SIGINT and SIGTERM are ignored from now on (main thread only): for a command that has its exit code and
    has printed its last line, so a Ctrl-C while the interpreter shuts down (seconds under load) does not end it by
    the signal instead (a shell shows 130 either way; its parent saw -2 in place of 0, 1 or 130)."""
    if _in_main_thread():
        for sig in _SIGNALS:
            signal.signal(sig, signal.SIG_IGN)


class SafeStop(contextlib.AbstractContextManager):
    """``with SafeStop(notice) as stop:``: the first SIGINT or SIGTERM raises ``KeyboardInterrupt`` (it stops what
    runs: a take-over, a control loop) unless ``stop.shield()`` came first; every later one, and every one after
    ``shield()``, is ignored (``notice`` printed once to stderr), so the stop the first one started runs to its end
    and says what happened. Main thread only (elsewhere signals cannot be caught: a no-op); the previous handlers
    come back on exit. Also a signal the process was started to ignore is caught: the robot must be stoppable."""

    def __init__(self, notice: str = "") -> None:
        self.notice = notice
        self.signals = 0
        """Stop signals received."""
        self._raised = self._noticed = False
        self._previous: dict[int, object] = {}

    def shield(self) -> None:
        """From now on no signal raises: the safe stop has begun."""
        self._raised = True

    def _handle(self, signum: int, frame) -> None:
        self.signals += 1
        if not self._raised:
            self._raised = True
            raise KeyboardInterrupt(signal.Signals(signum).name)
        if self.notice and not self._noticed:
            self._noticed = True
            print(self.notice, file=sys.stderr, flush=True)

    def __enter__(self) -> SafeStop:
        if _in_main_thread():
            self._previous = {sig: signal.signal(sig, self._handle) for sig in _SIGNALS}
        return self

    def __exit__(self, *exc) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous = {}
