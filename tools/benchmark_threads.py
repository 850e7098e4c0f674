"""Moved to benchmarks/benchmark_threads.py (same command line); this path only says so."""

raise SystemExit("tools/benchmark_threads.py moved: run python benchmarks/benchmark_threads.py (same arguments)")
