"""Benchmark scripts and the paper's experiments (``python -m benchmarks.paper``, see benchmarks/paper)."""
