"""Moved to benchmarks/measure_deploy_stops.py (same command line); this path only says so."""

raise SystemExit("tools/measure_deploy_stops.py moved: run python benchmarks/measure_deploy_stops.py (same arguments)")
