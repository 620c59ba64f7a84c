"""The benchmark: ``lightsq-bench`` sweeps (mesh x pipeline) jobs and writes their report.

cli -> callbacks / job -> child -> results / report -> summary, plots, sheet; ``profile``
and ``compare`` time single runs. Experiments built on it live outside the package, in
the repository's ``experiments/``.
"""
