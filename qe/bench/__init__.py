"""Benchmarks that print measured figures side by side: ``python -m qe.bench <name>``.

A benchmark may import any part of ``qe`` (it times them); nothing in ``qe`` imports it.
"""
