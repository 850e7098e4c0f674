"""Scripts that left tools/: their old paths fail with one line naming where they went."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
MOVED = {
    "benchmark_report.py": "benchmarks/benchmark_report.py",
    "benchmark_scaling.py": "benchmarks/benchmark_scaling.py",
    "benchmark_snapshot.py": "benchmarks/benchmark_snapshot.py",
    "benchmark_threads.py": "benchmarks/benchmark_threads.py",
    "measure_capacity.py": "benchmarks/measure_capacity.py",
    "measure_deploy_stops.py": "benchmarks/measure_deploy_stops.py",
    "fake_spot.py": "jacta_rl/deploy/testing.py",
}
"""Old name under tools/ -> the file it moved to."""


@pytest.mark.parametrize("old", sorted(MOVED))
def test_an_old_path_names_the_new_one(old: str) -> None:
    new = MOVED[old]
    assert (REPO / new).is_file()
    done = subprocess.run([sys.executable, f"tools/{old}", "--help"], cwd=REPO, capture_output=True, text=True)
    assert done.returncode == 1 and done.stdout == ""
    (line,) = done.stderr.splitlines()
    module = new.removesuffix(".py").replace("/", ".")
    assert f"tools/{old} moved" in line and (new in line or f"-m {module}" in line)
