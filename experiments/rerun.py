"""Rerun benchmark: what a threshold-only rerun costs against the full run.

    python -m experiments.rerun MESH [MESH ...] [--change KEY=VALUE ...] [--cache DIR]
                                  [--override KEY=VALUE ...]

For each mesh: the full ``lightsq`` run, every stage computed into the stage cache, then
the same config with the ``--change`` overrides (default ``prune.t_main=2.0``,
which changes the kept primitives of every development mesh), served from that cache.
Reported per mesh: both jobs' ``wall_seconds`` (loading the mesh and every stage, as in
``metrics.json``) and the sum of their recorded stage times, the rerun as a share of the
full run by each, N before and after, and the stages the rerun computed; then the
median and the total share over the meshes.

All jobs run in this one process, as the jobs of a sweep (``lightsq -m``) or of the
Python API do; starting a process (imports, Hydra: about 2 s) is paid by any run and is
on no job's clock. The cache is a fresh temporary folder unless ``--cache`` names an
empty one.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
from contextlib import nullcontext
from pathlib import Path

from lightsq.api import load_config
from lightsq.app import run_job
from lightsq.bench.summary import markdown_table


def measure(mesh_path: str, cache: Path, change=(), overrides=()) -> dict:
    """The full run and the changed rerun of one mesh, through ``cache``.

    Raises ``ValueError`` if the cache held stages of the full run already: the "full"
    run would then be a rerun itself.
    """
    base = [f"input={mesh_path}", f"cache.dir={cache}", *overrides]
    full = run_job(load_config("lightsq", base), None).metrics
    if full["cache_hits"]:
        raise ValueError(f"{cache}: the cache already holds stages of {mesh_path} "
                         f"({', '.join(full['cache_hits'])}); use an empty folder")
    rerun = run_job(load_config("lightsq", [*base, *change]), None).metrics
    return {"mesh": mesh_path, "full": full, "rerun": rerun}


def shares(row: dict) -> tuple[float, float]:
    """The rerun's share of the full run, by wall seconds and by summed stage seconds."""
    full, rerun = row["full"], row["rerun"]
    return (rerun["wall_seconds"] / full["wall_seconds"],
            sum(rerun["seconds"].values()) / sum(full["seconds"].values()))


def report(rows: list[dict]) -> str:
    """A Markdown table of the rows, then the median and total shares."""
    by_wall, by_stages = zip(*map(shares, rows))
    cells = []
    for r, wall, stages in zip(rows, by_wall, by_stages):
        full, rerun = r["full"], r["rerun"]
        computed = [s for s in rerun["seconds"] if s not in rerun["cache_hits"]]
        cells.append([Path(r["mesh"]).name, f"{full['wall_seconds']:.2f}",
                      f"{rerun['wall_seconds']:.2f}", f"{100 * wall:.1f} %",
                      f"{100 * stages:.1f} %", f"{full['N']} → {rerun['N']}", ", ".join(computed)])
    lines = markdown_table(["mesh", "full s", "rerun s", "by wall", "by stages", "N",
                            "rerun computed"], cells)
    total = [sum(r[k]["wall_seconds"] for r in rows) for k in ("rerun", "full")]
    total_stages = [sum(sum(r[k]["seconds"].values()) for r in rows) for k in ("rerun", "full")]
    lines += ["", (f"median share: {100 * statistics.median(by_wall):.2f} % by wall, "
                   f"{100 * statistics.median(by_stages):.2f} % by stage times; all together: "
                   f"{100 * total[0] / total[1]:.2f} % by wall, "
                   f"{100 * total_stages[0] / total_stages[1]:.2f} % by stage times")]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("meshes", nargs="+")
    ap.add_argument("--change", nargs="+", default=["prune.t_main=2.0"],
                    help="the overrides the rerun adds (a threshold change)")
    ap.add_argument("--override", nargs="*", default=[], help="overrides of both jobs")
    ap.add_argument("--cache", type=Path, help="an empty folder for the stage cache")
    args = ap.parse_args(argv)
    if args.cache is not None and args.cache.is_dir() and any(args.cache.iterdir()):
        ap.error(f"--cache {args.cache}: the folder is not empty")
    folder = (nullcontext(args.cache) if args.cache is not None
              else tempfile.TemporaryDirectory(prefix="lightsq-rerun-"))
    rows = []
    with folder as cache:
        for m in args.meshes:
            try:
                row = measure(m, Path(cache), args.change, args.override)
            except ValueError as err:
                ap.exit(1, f"experiments.rerun: {err}\n")
            rows.append(row)
            wall, stages = shares(row)
            print(f"{m}: full {row['full']['wall_seconds']:.2f} s, rerun "
                  f"{row['rerun']['wall_seconds']:.2f} s ({100 * wall:.1f} % by wall, "
                  f"{100 * stages:.1f} % by stage times)", flush=True)
    print("\n" + report(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
