"""Moved to benchmarks/benchmark_report.py (same command line); this path only says so."""

raise SystemExit("tools/benchmark_report.py moved: run python benchmarks/benchmark_report.py (same arguments)")
