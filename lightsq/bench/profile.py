"""Where one run's time goes: seconds per stage and the top functions.

    python -m lightsq.bench.profile MESH [--pipeline lightsq] [--top 25] [--cpu]
        [--override KEY=VALUE ...]

Runs the pipeline once on ``MESH`` without the stage cache, under :mod:`cProfile`, and
prints each stage's seconds (wall, and CPU time of the process, all threads) and the
functions with the most time of their own. ``--cpu`` makes the profiler count CPU time of the process
instead of wall time: on a machine other work is loading, CPU seconds stay comparable
between runs where wall seconds do not. The first run on a machine also compiles the
kernels (``numba``, cached afterwards): run twice and read the second.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import sys
import time
from pathlib import Path

from ..api import load_config
from ..app import build_pipeline, execute


def profile(mesh: str, pipeline: str, overrides=(), cpu: bool = False):
    """Run once without the cache; ``(run records, pstats.Stats)``."""
    cfg = load_config(pipeline, [f"input={mesh}", "cache.enabled=false", *overrides])
    graph = build_pipeline(cfg)
    prof = cProfile.Profile(time.process_time) if cpu else cProfile.Profile()
    prof.enable()
    result = execute(cfg, pipeline=graph)[0]
    prof.disable()
    return result.records, pstats.Stats(prof)


def report(mesh: str, records, stats: pstats.Stats, top: int) -> str:
    """The stage table and the top functions as text."""
    lines = [f"{Path(mesh).name}", "", f"{'stage':<14s}{'wall s':>9s}{'cpu s':>9s}"]
    for r in records:
        lines.append(f"{r.name:<14s}{r.seconds:9.2f}{r.cpu_seconds:9.2f}")
    lines.append(f"{'total':<14s}{sum(r.seconds for r in records):9.2f}"
                 f"{sum(r.cpu_seconds for r in records):9.2f}")
    buf = io.StringIO()
    stats.stream = buf
    stats.sort_stats("tottime").print_stats(top)
    body = buf.getvalue()
    lines += ["", body[body.find("ncalls"):] if "ncalls" in body else body]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mesh")
    ap.add_argument("--pipeline", default="lightsq")
    ap.add_argument("--top", type=int, default=25, help="functions listed (by own time)")
    ap.add_argument("--cpu", action="store_true", help="profile CPU time, not wall time")
    ap.add_argument("--override", nargs="*", default=[], help="extra config overrides")
    args = ap.parse_args(argv)
    if not Path(args.mesh).is_file():
        ap.exit(1, f"lightsq.bench.profile: {args.mesh}: file not found\n")
    records, stats = profile(args.mesh, args.pipeline, args.override, args.cpu)
    print(report(args.mesh, records, stats, args.top))
    return 0


if __name__ == "__main__":
    sys.exit(main())
