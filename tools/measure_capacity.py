"""Moved to benchmarks/measure_capacity.py (same command line); this path only says so."""

raise SystemExit("tools/measure_capacity.py moved: run python benchmarks/measure_capacity.py (same arguments)")
