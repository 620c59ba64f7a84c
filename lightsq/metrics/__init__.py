"""Evaluation metrics (paper §4) and the evaluation protocol.

:func:`evaluate` reports, for one input mesh and its abstraction:

* ``N``: the number of primitives;
* ``iou``: voxel IoU of the input's interior and the union of the primitives on the
  pipeline's grid (100^3 over the normalized cube), see :mod:`lightsq.metrics.volume`;
* ``overlap_rate``: ``Σ_x Σ_θ M_θ(x) / Σ_x [∪_θ M_θ(x)]`` on the same grid;
* ``cd``: Chamfer distance (sum of both mean L2 nearest-neighbour distances) between
  10,000 points sampled from the *visible* surface of the input and of the union of the
  primitives, see :mod:`lightsq.metrics.surface`;
* ``emd``: exact EMD (mean matched distance) on 2,000 of those points from each side.

CD and EMD are measured in the *evaluation frame*: the input's bounding box centred at
the origin with its longest side 2, ``y = (x - c) / h`` (``c`` the bbox centre, ``h`` half
its longest side). That is independent of the pipeline's normalization, so numbers are
comparable across methods. Primitives are tessellated in the normalized frame, mapped to
the input's coordinates by the frame (``x = center + scale * R p``) and then to the
evaluation frame.
"""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from lightsq.geometry.grid import Grid
from lightsq.metrics.surface import (
    chamfer_distance,
    earth_movers_distance,
    fibonacci_directions,
    tessellate_all,
    visible_hits,
    visible_surface_points,
)
from lightsq.metrics.volume import coverage_counts, mask_iou, overlap_rate, union_mask, voxel_iou
from lightsq.primitives import Frame, Primitive

#: Sample sizes of the protocol.
N_POINTS_CD = 10000
N_POINTS_EMD = 2000

__all__ = [
    "Reference", "chamfer_distance", "coverage_counts", "earth_movers_distance", "evaluate",
    "fibonacci_directions", "mask_iou", "overlap_rate", "tessellate_all", "union_mask",
    "reference_samples", "score", "visible_hits", "visible_surface_points", "voxel_iou",
]


@dataclass(frozen=True, eq=False)
class Reference:
    """The input's side of the protocol, which no primitive changes (computed once).

    ``points`` are the input's visible surface samples in the evaluation frame
    ``y = (x - center) / half``, drawn with ``seed``; :func:`score` seeds the primitives'
    side from it too, so one seed governs a whole evaluation.
    """

    points: np.ndarray
    center: np.ndarray
    half: float
    seed: int = 0


def reference_samples(mesh, seed: int = 0) -> Reference:
    """The evaluation frame of ``mesh`` (bbox centre, half its longest side) and its
    ``N_POINTS_CD`` visible surface samples there."""
    v = np.asarray(mesh.vertices, dtype=np.float64)
    lo, hi = v.min(axis=0), v.max(axis=0)
    c, h = 0.5 * (lo + hi), 0.5 * float((hi - lo).max())
    pts = visible_surface_points((v - c) / h, mesh.faces, n_points=N_POINTS_CD, seed=seed)
    return Reference(points=pts, center=c, half=h, seed=int(seed))


def evaluate(mesh, mesh_inside: np.ndarray, primitives: Sequence[Primitive], frame: Frame,
             grid: Grid, seed: int = 0) -> dict:
    """All metrics of one abstraction.

    Parameters
    ----------
    mesh : lightsq.io.Mesh
        The input, in its own coordinates (``vertices (n, 3)``, ``faces (m, 3)``).
    mesh_inside : (r, r, r) bool
        The input's interior voxels on ``grid`` (normalized frame).
    primitives : sequence of Primitive
        In the normalized frame.
    frame : Frame
        Maps the normalized frame to the input's coordinates.
    grid : Grid
    seed : int
        Seeds the point subsampling.

    Returns
    -------
    dict
        ``{"N": int, "iou": float, "overlap_rate": float, "cd": float, "emd": float}``.
        With no primitives, ``cd`` and ``emd`` are ``inf``.
    """
    return score(reference_samples(mesh, seed), mesh_inside, primitives, frame, grid)


def score(reference: Reference, mesh_inside: np.ndarray, primitives: Sequence[Primitive],
          frame: Frame, grid: Grid) -> dict:
    """:func:`evaluate` with the input's side already sampled (:func:`reference_samples`)."""
    seed = reference.seed
    primitives = list(primitives)
    mesh_inside = np.asarray(mesh_inside, dtype=bool)
    if mesh_inside.shape != grid.shape:
        raise ValueError(f"mesh_inside has shape {mesh_inside.shape}, grid is {grid.shape}")
    out = {"N": len(primitives)}
    pv, pf = tessellate_all(primitives)
    with ThreadPoolExecutor(1) as pool:
        emd = None
        if len(pf):
            # Normalized p -> input x = center + scale R p -> evaluation frame (x - c) / h.
            c, h = reference.center, reference.half
            pv = (frame.to_world(pv) - c) / h
            a = reference.points
            b = visible_surface_points(pv, pf, n_points=N_POINTS_CD, seed=seed + 1)
            # The EMD's solver releases the GIL: it runs while the rest is measured.
            emd = pool.submit(earth_movers_distance, a, b, N_POINTS_EMD, seed)
        counts = coverage_counts(primitives, grid)
        out.update(iou=mask_iou(mesh_inside, counts > 0), overlap_rate=overlap_rate(counts))
        if emd is None:
            out.update(cd=float("inf"), emd=float("inf"))
            return out
        out["cd"] = chamfer_distance(a, b)
        out["emd"] = emd.result()
    return out
