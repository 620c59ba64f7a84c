"""Multiscale benchmark: refine the worst-fitting primitives of a run and measure.

    python -m lightsq.bench.multiscale MESH [MESH ...] [--k 3]

For each mesh: the ``lightsq`` pipeline without targets, then with ``targets=auto``
(served from the cache up to prune); reports the IoU inside each refined region (at the
region's finer resolution, from the mesh) before and after -- recomputed here with the
stage's own :func:`~lightsq.geometry.multiscale.refine_region` and settings, so each
region is scored with its own replacements only -- and global CD / IoU / N.
"""

from __future__ import annotations

import argparse

from hydra.utils import instantiate
from threadpoolctl import threadpool_limits

from ..api import load_config
from ..app import run_job
from ..geometry.grid import Grid
from ..geometry.meshsdf import MeshSDF
from ..geometry.multiscale import refine_region
from ..io import load_mesh


def measure(mesh_path: str, k: int, overrides=()) -> dict:
    """Run ``lightsq`` without and with ``targets=auto``; local IoU of each refined region."""
    base = run_job(load_config("lightsq", [f"input={mesh_path}", *overrides]), None)
    cfg = load_config("lightsq", [f"input={mesh_path}", "stage.multiscale.targets=auto",
                                  f"stage.multiscale.k={k}", *overrides])
    refined = run_job(cfg, None)
    stage = instantiate(cfg.stage.multiscale, _convert_="all")
    before = base.abstraction
    mesh, _ = load_mesh(mesh_path)
    sdf_at = MeshSDF(before.frame.to_normalized(mesh.vertices), mesh.faces, stage.sign_rays)
    grid = Grid(int(cfg.stage.voxelize.resolution))
    sdf = sdf_at(grid.centers()).reshape(grid.shape)
    targets = stage.chosen(before.primitives, sdf, grid)
    rows = []
    for t in targets:
        region = stage.region(before.primitives[t], before.primitives, sdf_at, grid)
        with threadpool_limits(1):  # as the stage runs it
            _, iou_before, iou_after = refine_region(region, stage.fill_config(),
                                                     stage.split_options(), stage.split_min_ratio)
        rows.append((t, iou_before, iou_after))
    return {"mesh": mesh_path, "targets": rows, "before": base.metrics,
            "after": refined.metrics}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("meshes", nargs="+")
    ap.add_argument("--k", type=int, default=3)
    ap.add_argument("--override", nargs="*", default=[], help="extra Hydra overrides")
    args = ap.parse_args(argv)
    for m in args.meshes:
        r = measure(m, args.k, args.override)
        b, a = r["before"], r["after"]
        print(f"{m}: N {b['N']} -> {a['N']}  IoU {b['iou']:.4f} -> {a['iou']:.4f}  "
              f"CD {b['cd']:.4f} -> {a['cd']:.4f}")
        for t, lb, la in r["targets"]:
            print(f"   primitive {t}: local IoU {lb:.3f} -> {la:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
