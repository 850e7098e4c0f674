"""Signals: a stop request is a flag polled at safe points; a second Ctrl-C, or SIGTERM outside, unwinds."""

from __future__ import annotations

import os
import signal

import pytest

from jacta_warp import interrupt
from jacta_warp.interrupt import StopRequest, sigterm_raises


def test_a_stop_request_is_a_flag_until_ctrl_c_comes_again(ctrl_c, monkeypatch) -> None:
    clock = [100.0]
    monkeypatch.setattr(interrupt.time, "monotonic", lambda: clock[0])
    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    with StopRequest() as stop:
        assert not stop.requested
        os.kill(os.getpid(), signal.SIGINT)
        assert stop.requested
        os.kill(os.getpid(), signal.SIGINT)  # the same Ctrl-C, forwarded by torchrun at once
        os.kill(os.getpid(), signal.SIGTERM)  # torchrun's and timeout's SIGTERM after the first signal
        clock[0] += interrupt.SECOND_CTRL_C_AFTER + 0.1
        os.kill(os.getpid(), signal.SIGTERM)
        with pytest.raises(KeyboardInterrupt):  # Ctrl-C pressed again
            os.kill(os.getpid(), signal.SIGINT)
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before


def test_sigterm_unwinds_like_ctrl_c() -> None:
    before = signal.getsignal(signal.SIGTERM)
    with pytest.raises(KeyboardInterrupt), sigterm_raises():
        os.kill(os.getpid(), signal.SIGTERM)
    assert signal.getsignal(signal.SIGTERM) == before


def test_a_signal_the_process_ignores_stays_ignored() -> None:
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)  # as in a job started in the background
    try:
        with StopRequest() as stop:
            os.kill(os.getpid(), signal.SIGINT)
            assert not stop.requested
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, previous)
