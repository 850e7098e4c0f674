"""Signals: a stop request is a flag polled at safe points; a second Ctrl-C, or SIGTERM outside, unwinds."""

from __future__ import annotations

import os
import signal

import pytest

from jacta_warp import interrupt
from jacta_warp.interrupt import SafeStop, StopRequest, sigterm_raises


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


def test_a_safe_stop_is_stopped_by_one_signal_and_not_by_the_next(capsys) -> None:
    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)  # as in a job started in the background
    try:
        with SafeStop(notice="stopping safely") as stop:
            with pytest.raises(KeyboardInterrupt):  # the first stops what runs (a take-over, a control loop)
                os.kill(os.getpid(), signal.SIGINT)
            os.kill(os.getpid(), signal.SIGINT)  # Ctrl-C again, during the safe stop: noted, not obeyed
            os.kill(os.getpid(), signal.SIGTERM)
            assert stop.signals == 3
        assert capsys.readouterr().err == "stopping safely\n", "said once"
        with SafeStop() as stop:
            stop.shield()  # the run ended by itself; its safe stop has begun
            os.kill(os.getpid(), signal.SIGTERM)
            assert stop.signals == 1
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, previous)
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before


def test_stop_signals_are_ignored_once_a_command_has_its_exit_code() -> None:
    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    try:
        interrupt.ignore_stop_signals()
        os.kill(os.getpid(), signal.SIGINT)
        os.kill(os.getpid(), signal.SIGTERM)
    finally:
        signal.signal(signal.SIGINT, before[0])
        signal.signal(signal.SIGTERM, before[1])
