"""Tests of jacta_rl.deploy (a package, so its conftest does not shadow tests/conftest.py as module "conftest")."""
