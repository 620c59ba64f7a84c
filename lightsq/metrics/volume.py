"""Volumetric metrics on the voxel grid: voxel IoU and overlap rate (paper §4).

Protocol
--------
Everything is evaluated at the voxel centres of the :class:`~lightsq.geometry.grid.Grid`
over the normalized cube ``[-1, 1]^3`` (100^3 by default), in the normalized frame the
primitives live in. A voxel is covered by primitive ``θ`` when its centre is inside,
``f(R^T (x - t)) <= 1`` (``M_θ(x) = 1``).

* **IoU**: ``|I ∩ U| / |I ∪ U|`` where ``I`` are the input's interior voxels (given, e.g.
  the voxelize stage's ``sdf <= 0``) and ``U = ∪_θ M_θ`` is the union of the primitives.
* **Overlap rate**: ``OR = Σ_x Σ_θ M_θ(x) / Σ_x [∪_θ M_θ(x)]``; 1 means no voxel is
  covered twice, 2 means every covered voxel is covered by two primitives on average.

**Check grid** (:func:`check_grid_scores`): the same two figures on a grid of another
resolution, the input's interior there from the fit grid's distances and, near the
surface, from the mesh (:func:`check_interior`). Fitting and scoring on
the same voxel centres rewards a primitive whose surface sits anywhere between an inside
and an outside centre; centres of a grid whose resolution shares no centre with the fit
grid's (96 against 100 share none) fall in that slack at every phase, as a checker with a
grid of its own does.

Each primitive is tested only on the voxels of its own bounding box: a superquadric lies
inside its local box ``[-a, a]^3`` (each term of ``f`` is at most ``f``), whose world
box has half-extents ``|R| a``.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from lightsq.geometry import occupancy
from lightsq.geometry.grid import Grid
from lightsq.primitives import Primitive


def check_interior(sdf: np.ndarray, grid: Grid, vertices: np.ndarray, faces: np.ndarray,
                   check: Grid, sign: str = "auto") -> np.ndarray:
    """The input's interior at the centres of another grid, ``check.shape`` bool.

    A distance field is 1-Lipschitz: a check centre closer to its nearest fit centre than
    that centre's ``|sdf|`` lies on the same side. Only the others, a shell about two
    voxels thick around the surface, are asked of the mesh
    (:class:`~lightsq.geometry.meshsdf.MeshSDF`, the voxelize stage's inside test).

    Parameters
    ----------
    sdf : (r, r, r) float
        The fit grid's signed distances (negative inside).
    grid : Grid
        The fit grid.
    vertices, faces : the input mesh in the normalized frame
    check : Grid
    sign : {"auto", "winding", "rays"}
    """
    from lightsq.geometry.meshsdf import MeshSDF  # deferred: Open3D

    points = check.centers()
    near = grid.nearest(points)
    d = np.asarray(sdf)[near[:, 0], near[:, 1], near[:, 2]]
    inside = d < 0
    unsure = np.abs(d) <= np.linalg.norm(points - grid.point_of(near), axis=1)
    if unsure.any():
        _, inside[unsure] = MeshSDF(vertices, faces, sign).query(points[unsure])
    return inside.reshape(check.shape)


def check_grid_scores(sdf: np.ndarray, grid: Grid, vertices: np.ndarray, faces: np.ndarray,
                      primitives: Iterable[Primitive], resolution: int,
                      sign: str = "auto") -> dict:
    """Voxel IoU and overlap rate on a grid of ``resolution`` voxels per axis, the
    interior there from :func:`check_interior`.

    Returns
    -------
    dict
        ``resolution``, ``iou`` and ``overlap_rate``.
    """
    check = Grid(int(resolution))
    inside = check_interior(sdf, grid, vertices, faces, check, sign)
    counts = coverage_counts(primitives, check)
    return {"resolution": check.resolution, "iou": mask_iou(inside, counts > 0),
            "overlap_rate": overlap_rate(counts)}


def coverage_counts(primitives: Iterable[Primitive], grid: Grid) -> np.ndarray:
    """How many primitives cover each voxel centre.

    Parameters
    ----------
    primitives : iterable of Primitive
        In the normalized frame.
    grid : Grid

    Returns
    -------
    counts : (r, r, r) int32
    """
    counts = np.zeros(grid.shape, dtype=np.int32)
    for sl, mask in occupancy.each_inside((p.params() for p in primitives), grid):
        counts[sl] += mask
    return counts


def union_mask(primitives: Iterable[Primitive], grid: Grid) -> np.ndarray:
    """``(r, r, r)`` bool: voxel centres inside at least one primitive."""
    return occupancy.union_inside((p.params() for p in primitives), grid)


def mask_iou(a: np.ndarray, b: np.ndarray) -> float:
    """IoU of two boolean volumes of the same shape; 1.0 when both are empty."""
    union = int(np.count_nonzero(a | b))
    if union == 0:
        return 1.0
    return float(np.count_nonzero(a & b) / union)


def voxel_iou(mesh_inside: np.ndarray, primitives: Iterable[Primitive], grid: Grid) -> float:
    """Voxel IoU of the input's interior and the union of the primitives.

    Parameters
    ----------
    mesh_inside : (r, r, r) bool
        Interior voxels of the input on ``grid``.
    primitives : iterable of Primitive
    grid : Grid

    Returns
    -------
    float
        In ``[0, 1]``; 1.0 when both volumes are empty.
    """
    mesh_inside = np.asarray(mesh_inside, dtype=bool)
    if mesh_inside.shape != grid.shape:
        raise ValueError(f"mesh_inside has shape {mesh_inside.shape}, grid is {grid.shape}")
    return mask_iou(mesh_inside, union_mask(primitives, grid))


def overlap_rate(counts: np.ndarray) -> float:
    """Overlap rate ``Σ counts / #(counts > 0)``; 1.0 when nothing is covered.

    Parameters
    ----------
    counts : (r, r, r) int
        From :func:`coverage_counts`.
    """
    counts = np.asarray(counts)
    covered = int(np.count_nonzero(counts))
    if covered == 0:
        return 1.0
    return float(counts.sum(dtype=np.int64) / covered)
