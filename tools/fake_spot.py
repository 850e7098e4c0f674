"""Moved to jacta_rl/deploy/testing.py (same command line); this path only says so."""

raise SystemExit("tools/fake_spot.py moved: run python -m jacta_rl.deploy.testing (same arguments)")
