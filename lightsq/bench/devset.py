"""Benchmark lightsq pipelines on a set of meshes: metrics, seconds per stage, peak memory.

    python -m lightsq.bench.devset --pipelines carve mps --set devset --out outputs/bench

Each (mesh, pipeline) runs as its own ``lightsq`` process so that its peak memory
(``ru_maxrss`` from ``wait4``) and its wall time are its own. The development set lives
beside the repository (``../shared/data``); pass mesh paths to benchmark others.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data"
SETS = {
    "chair": ["lightsq_page/chair_raw.glb"],
    "devset": [f"lightsq_page/{n}_raw.glb" for n in
               ("111", "166", "306", "448", "chair", "loopy", "plane", "robot_six_leg")]
    + ["generated/hunyuan3d2_cartoon_girl.glb", "generated/hunyuan3d_office_chair.ply",
       "generated/trellis_ghost.ply", "generated/spar3d_elephant.glb"],
}
METRICS = ("N", "iou", "overlap_rate", "cd", "emd")


def run_one(mesh: Path, pipeline: str, run_dir: Path, cache: Path | None, extra) -> dict:
    exe = Path(sys.executable).with_name("lightsq")
    args = [str(exe), f"input={mesh}", f"pipeline={pipeline}", f"hydra.run.dir={run_dir}"]
    args += [f"cache.dir={cache}"] if cache else ["cache.enabled=false"]
    env = {**os.environ, "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS", "1")}
    t0 = time.perf_counter()
    with tempfile.TemporaryFile("w+") as fo, tempfile.TemporaryFile("w+") as fe:
        proc = subprocess.Popen([*args, *extra], stdout=fo, stderr=fe, env=env, text=True)
        # Reap the child ourselves: wait4 gives this child's own peak RSS (KiB on Linux).
        _, status, usage = os.wait4(proc.pid, 0)
        proc.returncode = os.waitstatus_to_exitcode(status)
        fe.seek(0)
        err = fe.read()
    wall = time.perf_counter() - t0
    rss = round(usage.ru_maxrss / 1024.0, 1)
    row = {"mesh": mesh.name, "pipeline": pipeline, "status": "ok" if proc.returncode == 0
           else "failed", "wall_s": round(wall, 2), "peak_rss_mb": rss}
    if proc.returncode != 0:
        row["reason"] = (err.strip().splitlines() or ["unknown"])[-1]
        return row
    m = json.loads((run_dir / "metrics.json").read_text())
    row.update({k: m.get(k) for k in METRICS})
    row["seconds"] = m["seconds"]
    row["cache_hits"] = m["cache_hits"]
    return row


def table(rows, pipelines) -> str:
    lines = ["| mesh | pipeline | N | IoU | OR | CD | EMD | wall s | peak MB |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r["status"] != "ok":
            lines.append(f"| {r['mesh']} | {r['pipeline']} | failed: {r.get('reason')} |")
            continue
        lines.append(f"| {r['mesh']} | {r['pipeline']} | {r['N']} | {r['iou']:.3f} | "
                     f"{r['overlap_rate']:.3f} | {r['cd']:.4f} | {r['emd']:.4f} | "
                     f"{r['wall_s']:.1f} | {r['peak_rss_mb']} |")
    lines += ["", "| pipeline | mean N | mean IoU | mean OR | mean CD | mean EMD | median s |",
              "|---|---|---|---|---|---|---|"]
    for p in pipelines:
        ok = [r for r in rows if r["pipeline"] == p and r["status"] == "ok"]
        if not ok:
            continue
        mean = {k: statistics.fmean(r[k] for r in ok) for k in METRICS}
        med = statistics.median(r["wall_s"] for r in ok)
        lines.append(f"| {p} | {mean['N']:.1f} | {mean['iou']:.3f} | {mean['overlap_rate']:.3f}"
                     f" | {mean['cd']:.4f} | {mean['emd']:.4f} | {med:.1f} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("meshes", nargs="*", help="mesh files (default: --set)")
    ap.add_argument("--set", default="devset", choices=sorted(SETS))
    ap.add_argument("--pipelines", nargs="+", default=["carve"])
    ap.add_argument("--out", default="outputs/bench")
    ap.add_argument("--cache", default=None, help="cache dir (default: no cache)")
    ap.add_argument("--override", nargs="*", default=[], help="extra Hydra overrides")
    args = ap.parse_args(argv)
    meshes = [Path(m) for m in args.meshes] or [DATA / m for m in SETS[args.set]]
    missing = [m for m in meshes if not m.exists()]
    if missing:
        print(f"bench: missing meshes: {', '.join(map(str, missing))}", file=sys.stderr)
        return 1
    out = Path(args.out) / time.strftime("%Y%m%d-%H%M%S")
    rows = []
    for mesh in meshes:
        for p in args.pipelines:
            row = run_one(mesh, p, out / p / mesh.stem, Path(args.cache) if args.cache else None,
                          args.override)
            rows.append(row)
            print(json.dumps(row), flush=True)
    (out / "results.json").write_text(json.dumps(rows, indent=1) + "\n")
    report = table(rows, args.pipelines)
    (out / "summary.md").write_text(report + "\n")
    print(report)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
