"""Signed distance of a triangle mesh on the grid (§3.1, Eq. 1-2), via Open3D ray casting.

The distance is exact (closest point on the triangles); the sign comes from a majority
vote of ray-parity tests along several random directions, which stays right for meshes
that are not perfectly closed (small holes, duplicated or flipped faces), where a single
ray or a winding-number test on broken orientation would flip whole regions.
"""

from __future__ import annotations

import numpy as np
import open3d as o3d

from ..progress import chunked
from .grid import Grid


def normalization(vertices: np.ndarray, grid: Grid, margin_voxels: float):
    """Centre and scale mapping the mesh into the grid: ``p = (x - center) / scale``.

    The bounding box is centred and its longest half-extent becomes
    ``1 - margin_voxels * V``, leaving an exterior band around the surface.
    """
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    center = (lo + hi) / 2.0
    half = float(np.max(hi - lo)) / 2.0
    target = 1.0 - margin_voxels * grid.voxel
    return center, half / target


class MeshSDF:
    """Signed distance of a triangle mesh at arbitrary points (negative inside)."""

    def __init__(self, vertices: np.ndarray, faces: np.ndarray, sign_rays: int = 3,
                 seed: int = 0):
        o3d.utility.random.seed(int(seed))
        self.sign_rays = int(sign_rays)
        self.scene = o3d.t.geometry.RaycastingScene()
        self.scene.add_triangles(np.ascontiguousarray(vertices, dtype=np.float32),
                                 np.ascontiguousarray(faces, dtype=np.uint32))

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """``(n, 3)`` points -> ``(n,)`` float32 signed distances."""
        pts = o3d.core.Tensor(np.ascontiguousarray(points, dtype=np.float32))
        dist = self.scene.compute_distance(pts).numpy()
        occ = self.scene.compute_occupancy(pts, nsamples=self.sign_rays).numpy() > 0.5
        return np.where(occ, -dist, dist).astype(np.float32)


def signed_distance(vertices: np.ndarray, faces: np.ndarray, grid: Grid, sign_rays: int = 3,
                    seed: int = 0) -> np.ndarray:
    """Full SDF of a mesh (already in the normalized frame) at the voxel centres.

    Parameters
    ----------
    vertices : (n, 3) float
    faces : (m, 3) int
    grid : Grid
    sign_rays : int
        Rays per voxel for the inside vote (odd).

    Returns
    -------
    sdf : (r, r, r) float32, negative inside
    """
    sdf = MeshSDF(vertices, faces, sign_rays, seed)
    return chunked(sdf, grid.centers(), "distance queries").reshape(grid.shape)
