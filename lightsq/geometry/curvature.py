"""Mean curvature of an SDF's level sets, and the shape's surface voxels.

The adaptive merge of §3.3.1 compares "the mean curvature evaluated on the respective
sides" of an interface (the ``H_1(p)``, ``H_2(p)`` of the S_curv equation). The paper does
not say where the curvature comes from; here it is the mean curvature of the SDF's level
sets,

    H = 1/2 div( grad(phi) / |grad(phi)| ),

computed with central differences (``numpy.gradient``) on a lightly Gaussian-smoothed SDF.
With ``phi`` negative inside, the normal ``grad(phi)/|grad(phi)|`` points outward and a
convex surface has ``H > 0``: a sphere of radius ``R`` gives ``H = 1/R``, a cylinder
``1/(2R)``, a plane ``0``; concave creases (e.g. where a thin rod meets a box) read ``H < 0``.
Curvature is in the units of the normalized frame (1/length), not per voxel.

Only the values near the zero level set are meaningful for the shape's surface: deep
inside, the level sets of a distance field fold at the medial axis. The merge therefore
reads ``H`` only at :func:`surface_voxels`.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage


def mean_curvature(sdf: np.ndarray, voxel: float, *, sigma: float = 1.0,
                   eps: float = 1e-8) -> np.ndarray:
    """Mean curvature ``H = 1/2 div(grad phi / |grad phi|)`` of every level set of ``sdf``.

    Parameters
    ----------
    sdf : (X, Y, Z) float
        Signed distance samples on a regular grid (negative inside), in frame units.
    voxel : float
        Grid spacing ``V`` (the same along all axes).
    sigma : float
        Standard deviation, in voxels, of the Gaussian smoothing applied to ``sdf`` before
        differentiation (0 disables it). One voxel removes the staircase noise of a sampled
        distance field while keeping features a few voxels wide.
    eps : float
        Floor of ``|grad phi|`` where the gradient vanishes (medial points).

    Returns
    -------
    (X, Y, Z) float32
        ``H`` at every sample, 1/length units; positive on convex surfaces.
    """
    phi = np.asarray(sdf, dtype=np.float32)
    if sigma > 0:
        phi = ndimage.gaussian_filter(phi, sigma=sigma, mode="nearest")
    grads = np.gradient(phi, voxel)
    norm = np.sqrt(grads[0] ** 2 + grads[1] ** 2 + grads[2] ** 2)
    np.maximum(norm, eps, out=norm)
    div = np.zeros_like(phi)
    for axis in range(3):
        div += np.gradient(grads[axis] / norm, voxel, axis=axis)
    return (0.5 * div).astype(np.float32, copy=False)


def surface_voxels(inside: np.ndarray) -> np.ndarray:
    """Inside voxels with at least one 6-neighbour outside the shape (or the grid).

    Parameters
    ----------
    inside : (X, Y, Z) bool
        Occupancy of the shape.

    Returns
    -------
    (X, Y, Z) bool
        The one-voxel-thick inner skin of the shape.
    """
    inside = np.asarray(inside, dtype=bool)
    padded = np.pad(inside, 1, constant_values=False)
    interior = padded[1:-1, 1:-1, 1:-1].copy()
    for axis in range(3):
        for shift in (-1, 1):
            interior &= np.roll(padded, shift, axis=axis)[1:-1, 1:-1, 1:-1]
    return inside & ~interior
