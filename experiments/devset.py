"""The development-set benchmark: a thin wrapper that runs ``lightsq-bench`` on a named set.

    python -m experiments.devset --pipelines carve mps --set devset --out outputs/bench
        [--data DIR] [MESH ...]

Each (mesh, pipeline) is one job of ``lightsq-bench`` (its own process, its own peak
memory); by default one job at a time (``--jobs 1``), so per-stage seconds are not
inflated by jobs competing for the cores, and without the stage cache unless ``--cache``
names one. The sets are paths under ``--data`` (by default ``shared/data`` beside the
repository; without it the run is skipped with a note); pass mesh paths to benchmark
others. Writes ``OUT/<time>/``: ``results.csv``, ``summary.md``, ``plots/``,
``contact_sheet.png`` and ``runs/``.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

#: Where the named sets are looked for unless ``--data`` says otherwise.
DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"
SETS = {
    "chair": ["lightsq_page/chair_raw.glb"],
    "devset": [f"lightsq_page/{n}_raw.glb" for n in
               ("111", "166", "306", "448", "chair", "loopy", "plane", "robot_six_leg")]
    + ["generated/hunyuan3d2_cartoon_girl.glb", "generated/hunyuan3d_office_chair.ply",
       "generated/trellis_ghost.ply", "generated/spar3d_elephant.glb"],
}


def bench_args(meshes, pipelines, out: Path, cache: str | None, jobs: int, overrides) -> list[str]:
    """The ``lightsq-bench`` command line for these settings."""
    quoted = ",".join("'" + str(m).replace("'", "\\'") + "'" for m in meshes)
    args = [f"data=[{quoted}]", f"pipelines=[{','.join(pipelines)}]", f"out={out}",
            f"hydra.launcher.n_jobs={jobs}"]
    args += [f"cache.dir={cache}"] if cache else ["cache.enabled=false"]
    return args + list(overrides)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("meshes", nargs="*", help="mesh files (default: --set)")
    ap.add_argument("--set", default="devset", choices=sorted(SETS))
    ap.add_argument("--data", type=Path, default=None,
                    help=f"the folder the sets' paths are under (default: {DATA})")
    ap.add_argument("--pipelines", nargs="+", default=["carve"])
    ap.add_argument("--out", default="outputs/bench")
    ap.add_argument("--cache", default=None, help="cache dir (default: no cache)")
    ap.add_argument("--jobs", type=int, default=1, help="jobs at once (default 1: clean timings)")
    ap.add_argument("--override", nargs="*", default=[], help="extra Hydra overrides")
    args = ap.parse_args(argv)
    data = args.data or DATA
    if not args.meshes and not data.is_dir():
        if args.data is not None:
            ap.error(f"--data {data}: no such folder")
        print(f"devset: skipped: no data folder at {data} (pass --data DIR or mesh paths)",
              file=sys.stderr)
        return 0
    meshes = [Path(m).resolve() for m in args.meshes] or [data / m for m in SETS[args.set]]
    missing = [m for m in meshes if not m.exists()]
    if missing:
        print(f"bench: missing meshes: {', '.join(map(str, missing))}", file=sys.stderr)
        return 1
    out = Path(args.out) / time.strftime("%Y%m%d-%H%M%S")
    exe = Path(sys.executable).with_name("lightsq-bench")
    cmd = [str(exe), *bench_args(meshes, args.pipelines, out, args.cache, args.jobs, args.override)]
    return subprocess.call(cmd)


if __name__ == "__main__":
    raise SystemExit(main())
