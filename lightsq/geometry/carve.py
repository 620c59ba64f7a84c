"""SDF carving (Eq. 6): turn the inside of a fitted superquadric into exterior.

Carving works on the full (unclamped) SDF; the TSDF is its re-clamp to ``[-tau, tau]``
(Eq. 2). The superquadric's radial distance stands in for its SDF here: it is exact on
the surface but overestimates depth in corner directions of box-like shapes, which only
changes how deep the carved region reads, never its sign.
"""

from __future__ import annotations

import numpy as np

from .occupancy import index_box
from .superquadric import radial_sdf as _radial_sdf


def carve_values(sdf: np.ndarray, phi_theta: np.ndarray) -> np.ndarray:
    """Eq. (6) on matching arrays of shape SDF values and primitive radial SDF values.

    Parameters
    ----------
    sdf : (n,) float
        Target SDF (negative inside the shape).
    phi_theta : (n,) float
        The primitive's radial SDF at the same points.

    Returns
    -------
    (n,) float
        The carved SDF: exterior unchanged; inside the primitive ``-phi_theta``; elsewhere
        inside the shape ``max(-phi_theta, sdf)``.
    """
    inside_shape = sdf < 0
    out = np.where(inside_shape & (phi_theta < 0), -phi_theta, sdf)
    outside_prim = inside_shape & (phi_theta >= 0)
    out = np.where(outside_prim, np.maximum(-phi_theta, sdf), out)
    return out.astype(sdf.dtype, copy=False)


def truncate(sdf: np.ndarray, tau: float) -> np.ndarray:
    """Eq. (2): the TSDF ``clamp(sdf, -tau, tau)``."""
    return np.clip(sdf, -tau, tau)


def carve_box(grid, params):
    """Index box ``[lo, hi)`` outside which carving ``params`` changes nothing."""
    return index_box(params, grid, pad=2 * grid.voxel)


def carve_into(sdf: np.ndarray, grid, params, owner: np.ndarray | None = None,
               index: int = -1, within=None) -> int:
    """Carve one primitive into a grid SDF in place (Eq. 6), on its bounding box only.

    Parameters
    ----------
    sdf : (r, r, r) float
        Full SDF on ``grid``, modified in place.
    params : (shape, scale, rotation, translation)
    owner : (r, r, r) int32, optional
        When given, every interior voxel whose value the carving changed is marked
        ``index``: its last updater (``fill.UpdateLog`` keeps every one, for §3.4).
    within : (lo, hi), optional
        Carve only the voxels of this index box (carving is per voxel, so a box carved
        piece by piece reads as carved whole).

    Returns
    -------
    int
        Number of interior voxels the primitive covered (now exterior).
    """
    shape, scale, R, t = params
    lo, hi = carve_box(grid, params)
    if within is not None:
        lo = tuple(max(int(a), int(b)) for a, b in zip(lo, within[0]))
        hi = tuple(min(int(a), int(b)) for a, b in zip(hi, within[1]))
    if any(b <= a for a, b in zip(lo, hi)):
        return 0
    sl = tuple(slice(a, b) for a, b in zip(lo, hi))
    block = sdf[sl]
    before = block.reshape(-1).astype(np.float64)
    phi = _radial_sdf(grid.centers(lo, hi), shape, scale, R, t)
    after = carve_values(before, phi)
    if owner is not None:
        changed = (after != before) & (before < 0)
        own = owner[sl].reshape(-1)
        own[changed] = index
        owner[sl] = own.reshape(block.shape)
    sdf[sl] = after.reshape(block.shape)
    return int(np.count_nonzero((phi < 0) & (before < 0)))
