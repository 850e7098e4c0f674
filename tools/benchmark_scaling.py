"""Moved to benchmarks/benchmark_scaling.py (same command line); this path only says so."""

raise SystemExit("tools/benchmark_scaling.py moved: run python benchmarks/benchmark_scaling.py (same arguments)")
