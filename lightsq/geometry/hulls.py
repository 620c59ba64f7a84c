"""Voxelize a set of convex hulls into a part-label volume."""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from .grid import Grid


def hull_planes(vertices: np.ndarray) -> np.ndarray | None:
    """Facet planes ``(f, 4)`` (``n . x + d <= 0`` inside) of a point set's hull."""
    try:
        return ConvexHull(np.asarray(vertices, dtype=np.float64), qhull_options="QJ").equations
    except (QhullError, ValueError):
        return None


def label_by_hulls(interior: np.ndarray, grid: Grid, hulls) -> np.ndarray:
    """Give every interior voxel the hull it is deepest in (or nearest to).

    A voxel's signed distance to a convex hull is taken as the largest of its facet
    plane distances (exact inside, a lower bound outside); each interior voxel goes to the
    hull where that value is smallest, so hulls that overlap or leave gaps still give a
    complete, disjoint labelling.

    Returns
    -------
    (r, r, r) int32, -1 outside the shape
    """
    labels = np.full(grid.shape, -1, dtype=np.int32)
    idx = np.flatnonzero(interior.reshape(-1))
    planes = [p for p in (hull_planes(h) for h in hulls) if p is not None]
    if len(idx) == 0 or not planes:
        labels.reshape(-1)[idx] = 0
        return labels
    pts = grid.centers()[idx]
    depth = np.stack([_max_plane_distance(pts, p) for p in planes], axis=1)
    labels.reshape(-1)[idx] = np.argmin(depth, axis=1).astype(np.int32)
    return labels


#: Bound on the (points, planes) table of one block, in entries (64 MB of float64).
_BLOCK = 1 << 23


def _max_plane_distance(pts: np.ndarray, planes: np.ndarray) -> np.ndarray:
    """``max_f (n_f . x + d_f)`` per point, in blocks of points: a CoACD hull can have
    thousands of facets, and a (voxels, facets) table at once would not fit in memory."""
    out = np.empty(len(pts))
    step = max(1, _BLOCK // len(planes))
    for a in range(0, len(pts), step):
        out[a:a + step] = np.max(pts[a:a + step] @ planes[:, :3].T + planes[:, 3], axis=1)
    return out
