"""Experiments on lightsq: lab scripts behind the figures of docs/benchmarks.md.

Not part of the installed package. Run them from the repository root, e.g.
``python -m experiments.rerun MESH...``; they use lightsq as a library and the
benchmark's report helpers (:mod:`lightsq.bench.summary`).
"""
