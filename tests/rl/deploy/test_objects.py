"""Object poses from a motion-capture bridge over UDP, and the watchdog on their staleness."""

from __future__ import annotations

import json
import socket
import time
from pathlib import Path

import numpy as np
import pytest

from jacta_rl.deploy import objects
from jacta_rl.deploy.deployment import prepare
from jacta_rl.deploy.loop import run
from jacta_rl.deploy.objects import UdpObjects
from jacta_rl.deploy.schedule import Schedule
from jacta_rl.deploy.settings import Safety
from jacta_rl.deploy.twin import Twin, TwinLink
from jacta_rl.policy import load_policy


class Arrivals:
    """``time`` for UdpObjects: the i-th packet is received at 10 + 0.05 i s, however late its thread reads it."""

    def __init__(self) -> None:
        self.count = 0

    def perf_counter(self) -> float:
        self.count += 1
        return 10.0 + 0.05 * (self.count - 1)


def test_udp_object_source_and_its_staleness(run_dir: Path, monkeypatch: pytest.MonkeyPatch):
    safety = Safety()
    dep = prepare(load_policy(run_dir), None, safety)
    with monkeypatch.context() as patched:
        patched.setattr(objects, "time", Arrivals())
        source = UdpObjects(dep, "udp://127.0.0.1:0")
        try:
            assert source.objects().received == -np.inf  # nothing yet: the loop reports "no object pose yet"
            sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            for x in (1.0, 1.01):
                packet = {"qpos": {"box": [x, 0.0, 0.25, 1.0, 0.0, 0.0, 0.0]}}
                sender.sendto(json.dumps(packet).encode(), source.address)
                time.sleep(0.05)
            deadline = time.time() + 10.0
            while source.objects().qpos.get("box", [0.0])[0] != 1.01:
                assert time.time() < deadline
                time.sleep(0.01)
            state = source.objects()  # 0.01 m in 0.05 s between the arrivals
            assert state.qvel["box"][0] == pytest.approx(0.2) and np.allclose(state.qvel["box"][1:], 0.0)
            sender.close()
        finally:
            source.close()
    twin = Twin(dep, 100.0)
    empty = UdpObjects(dep, "udp://127.0.0.1:0")
    try:
        schedule = Schedule(dep, 100.0, Safety(gain_ramp_s=0.05), n_actions=1)
        link = TwinLink(twin, dep, safety, 0)
        summary = run(dep, schedule, [link], empty, safety, twin, twin_is_robot=True)
    finally:
        empty.close()
    assert summary["stop_reason"] == "no object pose yet"
