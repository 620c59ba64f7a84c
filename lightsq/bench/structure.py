"""Structure benchmark: procedural shapes with known parts, lightsq against carve.

    python -m lightsq.bench.structure [--pipelines lightsq carve] [--shapes table mug ...]

Each shape (``lightsq.shapes``) is marching-cubed into a mesh, abstracted by each
pipeline, and scored by :func:`lightsq.metrics.structure.structure_scores`.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np
import open3d as o3d

from ..api import load_config
from ..app import run_job
from ..geometry.grid import Grid
from ..metrics.structure import structure_scores
from ..shapes import SHAPES, union_mesh


def write_shape(name: str, folder: Path) -> Path:
    v, f = union_mesh(SHAPES[name](), resolution=96)
    mesh = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(v),
                                     o3d.utility.Vector3iVector(f.astype(np.int32)))
    path = folder / f"{name}.ply"
    o3d.io.write_triangle_mesh(str(path), mesh)
    return path


def score_shape(name: str, pipeline: str, folder: Path, overrides=()) -> dict:
    path = write_shape(name, folder)
    cfg = load_config(pipeline, [f"input={path}", *overrides])
    job = run_job(cfg, None)
    grid = Grid(int(cfg.stage.voxelize.resolution))
    s = structure_scores(job.abstraction.primitives, SHAPES[name](), job.abstraction.frame, grid)
    return {"shape": name, "pipeline": pipeline, "N": len(job.abstraction.primitives),
            "iou": job.metrics["iou"], "pure_share": s["pure_share"],
            "parts_covered": s["parts_covered"]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pipelines", nargs="+", default=["lightsq", "carve"])
    ap.add_argument("--shapes", nargs="+", default=sorted(SHAPES))
    ap.add_argument("--override", nargs="*", default=["cache.enabled=false"])
    args = ap.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.shapes:
            for p in args.pipelines:
                rows.append(score_shape(name, p, Path(tmp), args.override))
                r = rows[-1]
                print(f"{r['shape']:<10} {r['pipeline']:<8} N {r['N']:3d}  IoU {r['iou']:.3f}  "
                      f"pure {r['pure_share']:.2f}  parts covered {r['parts_covered']:.2f}",
                      flush=True)
    print("\n| shape | " + " | ".join(f"{p} pure / covered / N" for p in args.pipelines) + " |")
    print("|---|" + "---|" * len(args.pipelines))
    for name in args.shapes:
        cells = [next(r for r in rows if r["shape"] == name and r["pipeline"] == p)
                 for p in args.pipelines]
        print(f"| {name} | " + " | ".join(
            f"{c['pure_share']:.2f} / {c['parts_covered']:.2f} / {c['N']}" for c in cells) + " |")
    for p in args.pipelines:
        mine = [r["pure_share"] for r in rows if r["pipeline"] == p]
        print(f"mean pure share {p}: {np.mean(mine):.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
