"""How fast jacta-deploy-spot stops after an E-stop or a lost robot server, against the fake Spot.

Each repeat starts a fake Spot (jacta_rl.deploy.testing), runs a 20-action ``--execute`` run of an untrained
spot_box_grasp checkpoint in a thread, and after 60 stream messages either E-stops the fake or shuts
its server down. Per repeat it records, relative to that event (host clock, s): when the control loop
stopped (``stopped_at``), when the tool closed its command stream, when the last message arrived, and
the last message's ``end_time`` (where the robot stops by itself, whatever the client does). The JSON
gives every repeat, the median and maximum of each, and the host's load average before and after
(other processes share the CPU).

    python benchmarks/measure_deploy_stops.py --repeats 10 --out benchmarks/results/deploy_stops_cpu_DATE.json
"""

from __future__ import annotations

import argparse
import datetime as dt
import importlib.metadata
import os
import platform
import shlex
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from jacta_rl.deploy.cli import deploy
from jacta_rl.deploy.testing import STAND, FakeSpot
from jacta_rl.train import TrainConfig, Trainer
from jacta_warp.files import write_json
from jacta_warp.task import load_task

TASK = "spot_box_grasp"


def one_stop(run_dir: Path, folder: Path, fault: str) -> dict[str, float]:
    """One run stopped by ``fault`` (``estop`` or ``server_loss``) after 60 messages; times after the fault, s."""
    robot = FakeSpot(folder / "certs").start()
    pose = STAND.copy()
    pose[12:19] = load_task(TASK).start_qpos.numpy()[:7]
    robot.set_pose(pose)
    args = ["--checkpoint", str(run_dir), "--hostname", "127.0.0.1", "--port", str(robot.port), "--execute"]
    args += ["--robot-cert", str(robot.ca_path), "--out", str(folder / "out"), "--gain-ramp-s", "0.2"]
    args += ["--actions", "20"]
    result: dict = {}
    thread = threading.Thread(target=lambda: result.update(summary=deploy(args)))
    thread.start()
    deadline = time.time() + 30.0
    while len(robot.state.messages) < 60:
        if time.time() > deadline:
            raise RuntimeError("fewer than 60 stream messages arrived")
        time.sleep(0.002)
    if fault == "estop":
        robot.estop()
        at = robot.event_time("estop")
    else:
        robot.shutdown()
        at = robot.event_time("shutdown")
    thread.join(timeout=60.0)
    if fault == "estop":
        robot.shutdown()
    summary, last = result["summary"], robot.state.messages[-1]
    end = last.request.joint_command.end_time.ToNanoseconds() * 1e-9 - robot.skew
    return {
        "loop_stopped_s": summary["stopped_at"] - at,
        "stream_closed_s": summary["stream_closed_at"][0] - at,
        "last_message_s": last.received - at,
        "robot_stops_by_s": end - at,
        "stop_reason": summary["stop_reason"],
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--repeats", type=int, default=10)
    p.add_argument("--out", type=Path, required=True)
    args = p.parse_args()
    os.environ.setdefault("BOSDYN_CLIENT_USERNAME", "user")
    os.environ.setdefault("BOSDYN_CLIENT_PASSWORD", "password")
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        run_dir = Path(tmp) / "run"
        Trainer(TASK, TrainConfig(epochs=1, device="cpu", rollouts=1, eval_episodes=1), run_dir).save(
            run_dir / "checkpoint.pt"
        )
        one_stop(run_dir, Path(tmp) / "warmup", "estop")
        runs = {
            fault: [one_stop(run_dir, Path(tmp) / f"{fault}{i}", fault) for i in range(args.repeats)]
            for fault in ("estop", "server_loss")
        }
    keys = ("loop_stopped_s", "stream_closed_s", "last_message_s", "robot_stops_by_s")
    stats = {
        fault: {k: {"median": float(np.median([r[k] for r in rs])), "max": float(max(r[k] for r in rs))} for k in keys}
        for fault, rs in runs.items()
    }
    write_json(
        args.out,
        {
            "what": "time from an E-stop / a lost server of the fake Spot to each stage of jacta-deploy-spot's stop, s",
            "date": dt.datetime.now().isoformat(timespec="seconds"),
            "command": shlex.join([sys.executable, *sys.argv]),
            "host": {"machine": platform.machine(), "cpus": os.cpu_count(), "python": platform.python_version()},
            "load_average_1_5_15_min": {"before": load_before, "after": os.getloadavg()},
            "versions": {n: importlib.metadata.version(n) for n in ("bosdyn-client", "grpcio", "torch", "mujoco")},
            "settings": {"rate_hz": 100.0, "estop_poll_s": 0.05, "command_horizon_s": 0.1, "repeats": args.repeats},
            "stats": stats,
            "runs": runs,
        },
    )
    for fault, s in stats.items():
        print(fault, {k: f"median {v['median'] * 1e3:.0f} ms, max {v['max'] * 1e3:.0f} ms" for k, v in s.items()})


if __name__ == "__main__":
    main()
