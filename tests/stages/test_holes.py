"""A generated mesh with holes abstracts like the closed one (winding-number sign)."""

import dataclasses

import numpy as np
import open3d as o3d

from lightsq.api import load_config
from lightsq.app import run_job
from lightsq.geometry import meshsdf
from lightsq.geometry.grid import Grid
from lightsq.io import load_mesh
from lightsq.metrics.volume import mask_iou, union_mask


def _patches_removed(vertices, faces, n_patches, share, seed=0):
    """Faces minus ``n_patches`` round patches holding ``share`` of them in all."""
    rng = np.random.default_rng(seed)
    centroids = vertices[faces].mean(axis=1)
    keep = np.ones(len(faces), bool)
    per = int(round(share * len(faces) / n_patches))
    for c in centroids[rng.choice(len(faces), n_patches, replace=False)]:
        keep[np.argsort(np.linalg.norm(centroids - c, axis=1))[:per]] = False
    return faces[keep]


def _in_frame(prim, src, dst):
    """A primitive of frame ``src`` expressed in frame ``dst`` (both world = c + s p)."""
    t = (np.asarray(src.center) + src.scale * prim.t - np.asarray(dst.center)) / dst.scale
    return dataclasses.replace(prim, translation=tuple(t),
                               scale=tuple(prim.a * src.scale / dst.scale))


def test_five_percent_of_the_faces_cut_away_in_patches(shared_data, tmp_path):
    path = shared_data / "lightsq_page" / "448_raw.glb"
    mesh, _ = load_mesh(path)
    faces = _patches_removed(mesh.vertices, mesh.faces, 6, 0.05)
    assert len(faces) <= 0.951 * len(mesh.faces)
    holed = tmp_path / "448_holes.ply"
    o3d.io.write_triangle_mesh(str(holed), o3d.geometry.TriangleMesh(
        o3d.utility.Vector3dVector(mesh.vertices), o3d.utility.Vector3iVector(faces.astype(np.int32))))

    closed_job = run_job(load_config("lightsq", [f"input={path}", "cache.enabled=false"]), None)
    holed_job = run_job(load_config("lightsq", [f"input={holed}", "cache.enabled=false"]), None)
    # The holed run's primitives, scored against the closed shape's interior.
    grid = Grid(100)
    closed_frame = closed_job.abstraction.frame
    prims = [_in_frame(p, holed_job.abstraction.frame, closed_frame)
             for p in holed_job.abstraction.primitives]
    sdf, _ = meshsdf.signed_distance(closed_frame.to_normalized(mesh.vertices), mesh.faces, grid)
    iou_holed = mask_iou(union_mask(prims, grid), sdf < 0)
    n_closed, n_holed = closed_job.metrics["N"], holed_job.metrics["N"]
    assert abs(iou_holed - closed_job.metrics["iou"]) <= 0.02, (iou_holed, closed_job.metrics["iou"])
    assert abs(n_holed - n_closed) <= 0.25 * n_closed, (n_holed, n_closed)
