"""benchmarks/benchmark_threads.py: one setting per fresh process, medians, and the default-over-fastest ratio."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

TOOL = Path(__file__).parents[2] / "benchmarks" / "benchmark_threads.py"


def test_a_tiny_measurement_writes_its_json(tmp_path: Path) -> None:
    out = tmp_path / "threads.json"
    root = str(Path(__file__).parents[2])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join((root, str(TOOL.parent)))}
    args = ["--settings", "1,auto", "--warmup", "1", "--repeats", "1", "--updates", "1", "--out", str(out)]
    subprocess.run([sys.executable, str(TOOL), *args], env=env, check=True, capture_output=True, timeout=600)
    report = json.loads(out.read_text())
    assert [r["torch_threads"] for r in report["results"]] == ["1", "auto"]
    assert [r["threads_in_use"] for r in report["results"]] == [1, 1], "auto is one thread on the CPU"
    for r in report["results"]:
        assert r["update_s_median"] > 0 and r["epoch_s_implied"] == 50 * (
            r["collect_s_median"] + 40 * r["update_s_median"]
        )
    fastest = min(r["epoch_s_implied"] for r in report["results"])
    assert report["default_over_fastest"] == report["results"][1]["epoch_s_implied"] / fastest
    assert len(report["load_average_before"]) == 3 and "torch" in report["versions"]
