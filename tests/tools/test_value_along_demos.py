"""tools/value_along_demos.py on a saved demo folder and checkpoints written the way jacta-train writes them."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch
import value_along_demos

from jacta_rl.buffers import load_demo_transitions
from jacta_rl.networks import make_actor_critic
from jacta_rl.train import CHECKPOINT_VERSION
from jacta_warp.planner.demos import save_demos


def checkpoint(path: Path, task, demos: Path, seed: int) -> torch.nn.Module:
    """A checkpoint with the fields the tool reads (version, task metadata, config, critic, epoch)."""
    torch.manual_seed(seed)
    _, critic = make_actor_critic(task.nq + task.nv, task.nu, activation="relu")  # not the default: read from config
    meta = {"task": task.name, "nq": task.nq, "nv": task.nv, "robot_joints": list(task.spec.robot_joints)}
    config = {"gamma": 0.98, "demos": str(demos), "activation": "relu"}
    torch.save({"version": CHECKPOINT_VERSION, "task": meta, "config": config, "critic": critic.state_dict(),
                "epoch": seed}, path)  # fmt: skip
    return critic.module.eval()


def test_tables_and_figure_of_two_checkpoints(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    from conftest import box_push_demos

    task, demos = box_push_demos()
    save_demos(demos, tmp_path / "demos", task)
    first = checkpoint(tmp_path / "a.pt", task, tmp_path / "demos", seed=1)
    checkpoint(tmp_path / "b.pt", task, tmp_path / "demos", seed=2)
    out = tmp_path / "front"
    value_along_demos.main(["--run", f"a={tmp_path / 'a.pt'}", "--run", f"b={tmp_path / 'b.pt'}", "--out", str(out)])
    report = json.loads(out.with_suffix(".json").read_text())
    transitions = load_demo_transitions(tmp_path / "demos", task)
    a = report["runs"]["a"]
    assert sum(a["count"]) == transitions.batch_size[0] and a["epoch"] == 1
    last = transitions["next", "done"].reshape(-1)
    with torch.no_grad():
        q_last = first(transitions["observation"], transitions["goal"], transitions["action"]).reshape(-1)[last]
    assert a["q_demo"][0] == pytest.approx(float(q_last.quantile(0.5)), abs=1e-5)  # 0 steps before the end
    assert report["runs"]["a"]["q_demo"] != report["runs"]["b"]["q_demo"]
    assert out.with_suffix(".png").stat().st_size > 0
    assert "a (epoch 1)" in capsys.readouterr().out


def test_refuses_bad_run_arguments(tmp_path: Path) -> None:
    with pytest.raises(SystemExit):
        value_along_demos.main(["--run", str(tmp_path)])  # no LABEL=
    (tmp_path / "x.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="cannot read checkpoint"):
        value_along_demos.main(["--run", f"x={tmp_path / 'x.pt'}"])
    torch.save({"version": 1}, tmp_path / "old.pt")
    with pytest.raises(SystemExit, match="not a jacta-train checkpoint"):
        value_along_demos.main(["--run", f"old={tmp_path / 'old.pt'}"])
