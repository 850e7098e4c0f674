"""Moved to benchmarks/benchmark_snapshot.py (same command line); this path only says so."""

raise SystemExit("tools/benchmark_snapshot.py moved: run python benchmarks/benchmark_snapshot.py (same arguments)")
