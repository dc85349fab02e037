"""Benchmarks (scripts): ``python experiments/benchmarks/<name>.py``."""
