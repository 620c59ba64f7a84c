"""SDF carving (Eq. 6): turn the inside of a fitted superquadric into exterior.

Carving works on the full (unclamped) SDF; the TSDF is its re-clamp to ``[-tau, tau]``
(Eq. 2). The superquadric's radial distance stands in for its SDF here: it is exact on
the surface but overestimates depth in corner directions of box-like shapes, which only
changes how deep the carved region reads, never its sign.
"""

from __future__ import annotations

import numpy as np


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
