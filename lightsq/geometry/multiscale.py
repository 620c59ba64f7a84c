"""Multiscale fitting (§3.5, Eq. 8): refine one primitive's region at a finer resolution.

For a primitive ``theta = [e1, e2, a, g(R, t)]`` the axis-aligned dilated version
``theta~ = [e1, e2, a + delta, g(0, 0)]`` (Eq. 8) delimits the region to refine. The
shape's SDF is sampled *from the mesh* (the coarse grid holds no finer detail) at the
points ``g(x)`` for ``x`` inside ``theta~``, on a cubic grid of the region's own frame, so
the region is axis-aligned there. The field is limited to ``theta~`` and the other
primitives are carved out of it (Eq. 6), so refined primitives neither leave the region
nor enter their neighbours; it is split evenly along each axis and every partition is
filled with the carving fill. The results map back through ``g``.

Local fit quality (:func:`local_errors`) picks the worst primitives for ``auto`` targets.
"""

from __future__ import annotations

import numpy as np

from . import superquadric as sq
from .blocks import block_fit, regrow
from .carve import carve_into
from .fill import FillConfig, carving_fill
from .grid import Grid


def region_frame(params, delta: float):
    """Half-size ``L`` of the cube holding the dilated primitive, and its scales."""
    dil = np.asarray(params[1], dtype=np.float64) + delta
    return float(np.max(dil)), dil


def to_region(params, frame_params, L: float):
    """A primitive in the region's unit frame ``u = R^T (p - t) / L``."""
    s, a, R, t = params
    _, _, R0, t0 = frame_params
    return (np.asarray(s), np.asarray(a) / L, R0.T @ np.asarray(R), R0.T @ (np.asarray(t) - t0) / L)


def from_region(params, frame_params, L: float):
    """Inverse of :func:`to_region`."""
    s, a, R, t = params
    _, _, R0, t0 = frame_params
    return (np.asarray(s), np.asarray(a) * L, R0 @ np.asarray(R), R0 @ (np.asarray(t) * L) + t0)


def region_field(target, others, sdf_at, delta: float, resolution: int):
    """The target's region at ``resolution^3``: SDF (in region units) and the grid.

    Parameters
    ----------
    target : (shape, scale, rotation, translation)
        In the normalized frame.
    others : list of primitives (same form) to carve out.
    sdf_at : callable
        ``sdf_at(points (n, 3)) -> (n,)`` the shape's SDF at normalized points, from the mesh.

    Returns
    -------
    field : (r, r, r) float32
        Mesh SDF divided by ``L``, exterior outside ``theta~`` and inside the others.
    grid : Grid
        Over the region's unit cube.
    L : float
    """
    L, dil = region_frame(target, delta)
    grid = Grid(int(resolution))
    u = grid.centers()
    p = target[3] + (L * u) @ np.asarray(target[2]).T
    field = (np.asarray(sdf_at(p), dtype=np.float64) / L)
    # Eq. (8): only points inside the axis-aligned dilated primitive belong to the region.
    inside_dil = sq.radial_sdf(u, target[0], dil / L, np.eye(3), np.zeros(3))
    field = np.maximum(field, inside_dil).astype(np.float32).reshape(grid.shape)
    for other in others:
        carve_into(field, grid, to_region(other, target, L))
    return field, grid, L


def split_counts(scales: np.ndarray, splits: int, min_ratio: float) -> list[int]:
    """Partitions per axis: ``splits`` along axes at least ``min_ratio`` of the longest.

    The paper splits "evenly along each axis"; halving the thin axis of a plate-like
    primitive leaves slabs too thin to fit, so short axes stay whole (``min_ratio = 0``
    splits every axis, as written).
    """
    longest = float(np.max(scales))
    return [splits if s >= min_ratio * longest else 1 for s in scales]


def partition_labels(field: np.ndarray, grid: Grid, scales_u: np.ndarray, counts):
    """Label the region's interior voxels by the even partition of its dilated box.

    Returns ``(r, r, r)`` int32: partition index inside the shape, -1 elsewhere.
    """
    ax = grid.axis()
    cell = []
    for d, (s, n) in enumerate(zip(scales_u, counts)):
        edges = np.linspace(-s, s, n + 1)[1:-1]
        cell.append(np.searchsorted(edges, ax))
    idx = (cell[0][:, None, None] * counts[1] + cell[1][None, :, None]) * counts[2] \
        + cell[2][None, None, :]
    return np.where(field < 0, idx, -1).astype(np.int32)


def refine(target, others, sdf_at, cfg: FillConfig, delta: float, resolution: int,
           splits: int, min_ratio: float = 0.5):
    """Refined primitives replacing ``target``, in the normalized frame.

    The partitions are fitted as Light-SQ fits convex parts (§3.3.2): one superquadric
    per partition on its own SDF (block), each refitted against the region carved by the
    others so the partition cuts do not become seams (regrow), then the carving fill of
    what is left.
    """
    field, grid, L = region_field(target, others, sdf_at, delta, resolution)
    _, dil = region_frame(target, delta)
    labels = partition_labels(field, grid, dil / L, split_counts(dil, splits, min_ratio))
    block, _ = block_fit(labels, field, grid, cfg.fit, cfg.min_new_voxels)
    params, _, carved, owner = regrow(block, field, grid, cfg.fit, cfg.min_new_voxels)
    rest = carving_fill(carved, grid, cfg, owner=owner, start_index=len(params))
    return [from_region(p, target, L) for p in list(params) + list(rest.primitives)]


def local_iou(target_region_prims, target, others, sdf_at, delta: float, resolution: int):
    """IoU inside the target's region (minus the other primitives) at ``resolution^3``.

    ``target_region_prims`` are the primitives that now cover the region (the target
    itself before refinement, its replacements after).
    """
    field, grid, L = region_field(target, others, sdf_at, delta, resolution)
    u = grid.centers()
    L_, dil = region_frame(target, delta)
    region = sq.radial_sdf(u, target[0], dil / L, np.eye(3), np.zeros(3)) <= 0
    for o in others:
        region &= ~sq.inside(u, *to_region(o, target, L))
    shape_in = (field.reshape(-1) < 0) & region
    cover = np.zeros(len(u), dtype=bool)
    for p in target_region_prims:
        cover |= sq.inside(u, *to_region(p, target, L))
    cover &= region
    union = np.count_nonzero(shape_in | cover)
    return float(np.count_nonzero(shape_in & cover) / union) if union else 1.0


def local_errors(primitives, sdf: np.ndarray, grid: Grid) -> np.ndarray:
    """Misfit volume near each primitive: voxels where shape and union disagree.

    Every voxel where the input's interior and the primitives' union differ is charged
    to the primitive whose radial SDF is smallest there (the nearest by radial distance).

    Returns
    -------
    (N,) int, voxels charged to each primitive
    """
    n = len(primitives)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    covered = np.zeros(grid.shape, dtype=bool)
    for p in primitives:
        s, a, R, t = p
        half = np.abs(R) @ a
        lo, hi = grid.index_box(t - half, t + half)
        if all(h > l for l, h in zip(lo, hi)):
            sl = tuple(slice(l, h) for l, h in zip(lo, hi))
            covered[sl] |= sq.inside(grid.centers(lo, hi), *p).reshape(covered[sl].shape)
    pts = grid.centers()
    covered = covered.reshape(-1)
    wrong = np.flatnonzero((np.asarray(sdf).reshape(-1) < 0) != covered)
    if len(wrong) == 0:
        return np.zeros(n, dtype=np.int64)
    d = np.stack([sq.radial_sdf(pts[wrong], *p) for p in primitives], axis=1)
    return np.bincount(np.argmin(d, axis=1), minlength=n).astype(np.int64)
