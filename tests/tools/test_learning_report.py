"""tools/learning_report.py: grouping seeds, steps to success, and bad run folders."""

from __future__ import annotations

import json
import shlex
from pathlib import Path

import learning_report
import pytest
import torch


def fake_run(folder: Path, success: list[float], steps_per_epoch: int = 100) -> Path:
    folder.mkdir(parents=True)
    rows = ["epoch,env_steps,success_rate,loss_actor,loss_value,seconds"]
    rows += [f"{i + 1},{(i + 1) * steps_per_epoch},{s},0.1,0.01,1.0" for i, s in enumerate(success)]
    (folder / "metrics.csv").write_text("\n".join(rows) + "\n")
    torch.save({"config": {"seed": 0}, "task": {"task": "box_push"}}, folder / "checkpoint.pt")
    return folder


def test_median_steps_to_success_per_label(tmp_path: Path) -> None:
    a = fake_run(tmp_path / "a", [0.0, 0.5, 0.9, 1.0])  # 300 steps
    b = fake_run(tmp_path / "b", [0.0, 1.0])  # 200 steps
    c = fake_run(tmp_path / "c", [0.0, 0.0, 0.0])  # never
    d = fake_run(tmp_path / "d", [0.0, 0.2])  # never
    args = ["--run", f"demos={a}", "--run", f"demos={b}", "--run", f"demos={c}", "--run", f"ddpg={d}",
            "--title", "box push (CPU)", "--out", str(tmp_path / "out" / "curves")]  # fmt: skip
    report = learning_report.main(args)
    assert shlex.split(report["command"]) == ["learning_report.py", *args]  # re-runnable as recorded
    demos, ddpg = report["summary"]["demos"], report["summary"]["ddpg"]
    assert (demos["runs"], demos["reached"], demos["median_env_steps_to_success"]) == (3, 2, 300.0)
    assert demos["median_seconds_to_success"] == 3.0  # 1 s per epoch
    assert (ddpg["reached"], ddpg["median_env_steps_to_success"]) == (0, None)
    assert json.loads((tmp_path / "out" / "curves.json").read_text())["summary"] == report["summary"]
    assert (tmp_path / "out" / "curves.png").stat().st_size > 0


def test_rejects_a_folder_without_metrics(tmp_path: Path) -> None:
    with pytest.raises(SystemExit, match=r"no metrics\.csv"):
        learning_report.main(["--run", f"x={tmp_path}", "--out", str(tmp_path / "r")])
    (tmp_path / "metrics.csv").write_text("epoch,env_steps,success_rate,seconds\n1,100,0.0,1.0\n")
    with pytest.raises(SystemExit, match=r"no checkpoint\.pt"):
        learning_report.main(["--run", f"x={tmp_path}", "--out", str(tmp_path / "r")])
    with pytest.raises(SystemExit, match="LABEL=DIR"):
        learning_report.main(["--run", str(tmp_path), "--out", str(tmp_path / "r")])


def test_a_float32_rate_of_nine_in_ten_reaches_0_9(tmp_path: Path) -> None:
    """Older runs stored 9 / 10 as a float32 mean, 0.8999999761581421: it reaches 0.9 at its epoch."""
    run = fake_run(tmp_path / "a", [0.0, 0.8999999761581421, 1.0])
    report = learning_report.main(["--run", f"a={run}", "--out", str(tmp_path / "r")])
    assert report["summary"]["a"]["median_env_steps_to_success"] == 200.0
