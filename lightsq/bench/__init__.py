"""Benchmarks: dataset runs and result tables."""
