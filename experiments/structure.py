"""Structure benchmark: procedural shapes with known parts, lightsq against carve.

    python -m experiments.structure [--pipelines lightsq carve] [--shapes table mug ...]
                                      [--poses upright turned tilted steep]

Each shape (``lightsq.shapes``), turned by each pose of :data:`POSES` (upright alone by
default), is marching-cubed into a mesh, abstracted by each pipeline, and scored by
:func:`lightsq.metrics.structure.structure_scores` against its parts in that pose.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np
import open3d as o3d
from scipy.spatial.transform import Rotation

from lightsq.api import load_config
from lightsq.app import run_job
from lightsq.bench.summary import markdown_table
from lightsq.geometry.grid import Grid
from lightsq.metrics.structure import structure_scores
from lightsq.shapes import SHAPES, turn, union_mesh

#: Fixed poses, as x, y, z Euler angles in degrees (extrinsic): the shapes are built
#: upright (z up); ``turned`` spins them about z, ``tilted`` and ``steep`` tip them over.
POSES = {"upright": (0, 0, 0), "turned": (0, 0, 30), "tilted": (30, 45, 20), "steep": (60, -20, 10)}


def pose_rotation(pose: str) -> np.ndarray:
    """``(3, 3)`` rotation of a pose of :data:`POSES`."""
    return Rotation.from_euler("xyz", POSES[pose], degrees=True).as_matrix()


def posed_parts(name: str, pose: str = "upright") -> list:
    """The known parts of shape ``name`` in ``pose``."""
    return turn(SHAPES[name](), pose_rotation(pose))


def write_shape(name: str, folder: Path, pose: str = "upright", resolution: int = 96) -> Path:
    v, f = union_mesh(posed_parts(name, pose), resolution=resolution)
    mesh = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(v),
                                     o3d.utility.Vector3iVector(f.astype(np.int32)))
    path = folder / f"{name}_{pose}_{resolution}.ply"
    o3d.io.write_triangle_mesh(str(path), mesh)
    return path


def score_shape(name: str, pipeline: str, folder: Path, overrides=(), pose: str = "upright",
                mesh_resolution: int = 96) -> dict:
    path = write_shape(name, folder, pose, mesh_resolution)
    cfg = load_config(pipeline, [f"input={path}", *overrides])
    job = run_job(cfg, None)
    grid = Grid(int(cfg.stage.voxelize.resolution))
    s = structure_scores(job.abstraction.primitives, posed_parts(name, pose), job.abstraction.frame, grid)
    return {"shape": name, "pipeline": pipeline, "pose": pose, "N": len(job.abstraction.primitives),
            "iou": job.metrics["iou"], "pure_share": s["pure_share"],
            "parts_covered": s["parts_covered"]}


def pose_summary(rows: list[dict]) -> dict:
    """Per ``(pipeline, pose)``: mean pure share, mean and least parts covered, mean N."""
    out = {}
    for key in dict.fromkeys((r["pipeline"], r["pose"]) for r in rows):
        mine = [r for r in rows if (r["pipeline"], r["pose"]) == key]
        out[key] = {"pure": float(np.mean([r["pure_share"] for r in mine])),
                    "covered": float(np.mean([r["parts_covered"] for r in mine])),
                    "least_covered": float(min(r["parts_covered"] for r in mine)),
                    "N": float(np.mean([r["N"] for r in mine]))}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pipelines", nargs="+", default=["lightsq", "carve"])
    ap.add_argument("--shapes", nargs="+", default=sorted(SHAPES))
    ap.add_argument("--poses", nargs="+", default=["upright"], choices=sorted(POSES))
    ap.add_argument("--override", nargs="*", default=["cache.enabled=false"])
    args = ap.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.shapes:
            for pose in args.poses:
                for p in args.pipelines:
                    rows.append(score_shape(name, p, Path(tmp), args.override, pose))
                    r = rows[-1]
                    print(f"{r['shape']:<10} {pose:<8} {r['pipeline']:<8} N {r['N']:3d}  "
                          f"IoU {r['iou']:.3f}  pure {r['pure_share']:.2f}  "
                          f"parts covered {r['parts_covered']:.2f}", flush=True)
    cells = []
    for name in args.shapes:
        for pose in args.poses:
            mine = [next(r for r in rows if (r["shape"], r["pose"], r["pipeline"]) == (name, pose, p))
                    for p in args.pipelines]
            cells.append([name, pose, *(f"{c['pure_share']:.2f} / {c['parts_covered']:.2f} / {c['N']}"
                                        for c in mine)])
    print("\n" + "\n".join(markdown_table(
        ["shape", "pose", *(f"{p} pure / covered / N" for p in args.pipelines)], cells)))
    summary = [[p, pose, f"{m['pure']:.3f}", f"{m['covered']:.2f}", f"{m['least_covered']:.2f}",
                f"{m['N']:.1f}"] for (p, pose), m in pose_summary(rows).items()]
    print("\n" + "\n".join(markdown_table(
        ["pipeline", "pose", "mean pure", "mean covered", "least covered", "mean N"], summary)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
