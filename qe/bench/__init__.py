"""Benchmarks that print measured figures side by side: ``python -m qe.bench env``."""
