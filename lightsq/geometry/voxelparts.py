"""Voxel parts on the grid: cropping a part to its box, its boundary, the cut faces it
shares with the rest of the shape, and where the surface is seen from the interior's
boundary voxels. The convex split and its concavity measures
(:mod:`lightsq.geometry.convexity`, :mod:`lightsq.geometry.mcts`) work on parts this way.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

_EPS = 1e-9


def crop(part) -> tuple[np.ndarray, np.ndarray]:
    """Crop a part to its bounding box.

    Parameters
    ----------
    part : (X, Y, Z) bool array, or (n, 3) int voxel indices

    Returns
    -------
    lo : (3,) int
        Index of the box's first voxel.
    mask : (x, y, z) bool
        The part inside its tight bounding box (empty ``(0, 0, 0)`` if the part is).
    """
    part = np.asarray(part)
    if part.ndim == 3:
        idx = np.argwhere(part.astype(bool, copy=False))
    elif part.ndim == 2 and part.shape[1] == 3:
        idx = part.astype(np.int64)
    elif part.size == 0:
        idx = np.zeros((0, 3), np.int64)
    else:
        raise ValueError(f"a part is a 3-D mask or (n, 3) indices, got shape {part.shape}")
    if len(idx) == 0:
        return np.zeros(3, np.int64), np.zeros((0, 0, 0), bool)
    lo = idx.min(axis=0)
    mask = np.zeros(tuple(idx.max(axis=0) - lo + 1), bool)
    mask[tuple((idx - lo).T)] = True
    return lo, mask


def boundary(mask: np.ndarray) -> np.ndarray:
    """Part voxels with a non-part 6-neighbour (outside the box counts as non-part).

    Parameters
    ----------
    mask : (x, y, z) bool

    Returns
    -------
    (x, y, z) bool
    """
    inner = np.zeros_like(mask)
    inner[1:-1, 1:-1, 1:-1] = mask[1:-1, 1:-1, 1:-1]
    for ax in range(3):
        for sh in (slice(None, -2), slice(2, None)):
            sl = [slice(1, -1)] * 3
            sl[ax] = sh
            inner[1:-1, 1:-1, 1:-1] &= mask[tuple(sl)]
    return mask & ~inner


def box_slices(lo, shape) -> tuple[slice, ...]:
    """Index of the box of ``shape`` voxels starting at voxel ``lo``."""
    return tuple(slice(int(o), int(o) + int(n)) for o, n in zip(lo, shape))


def surface_offsets(sdf: np.ndarray, voxel: float, max_shift: float = 1.0) -> np.ndarray:
    """Where the surface is, seen from each interior voxel on it (input of ``h_s``).

    A voxel is on the surface if it is interior (``sdf < 0``) and a 6-neighbour is not
    (or lies beyond the grid). Its surface point is its centre moved to the zero level
    set along the SDF's gradient, ``-sdf / V * grad / |grad|`` in voxel units (central
    differences). A surface voxel of an exact SDF is at most a voxel from the surface, so
    the shift is capped at ``max_shift`` voxels: an inexact SDF (a clamped or smoothed
    one) cannot throw a point further.

    Parameters
    ----------
    sdf : (X, Y, Z) float
        Signed distance on the grid, normalized units.
    voxel : float
        Voxel edge ``V``.
    max_shift : float
        Longest shift, in voxels.

    Returns
    -------
    (X, Y, Z, 3) float32
        The shift of each surface voxel's centre in voxel units; NaN off the surface.
    """
    sdf = np.asarray(sdf, dtype=np.float64)
    idx = np.argwhere(boundary(sdf < 0))
    out = np.full(sdf.shape + (3,), np.nan, np.float32)
    if len(idx) == 0:
        return out
    grad = np.empty((len(idx), 3))
    for ax in range(3):
        up, dn = idx.copy(), idx.copy()
        up[:, ax] = np.minimum(idx[:, ax] + 1, sdf.shape[ax] - 1)
        dn[:, ax] = np.maximum(idx[:, ax] - 1, 0)
        grad[:, ax] = (sdf[tuple(up.T)] - sdf[tuple(dn.T)]) / np.maximum(up[:, ax] - dn[:, ax], 1)
    norm = np.linalg.norm(grad, axis=1)
    unit = grad / np.where(norm > _EPS, norm, 1.0)[:, None]
    shift = -(sdf[tuple(idx.T)] / voxel)[:, None] * unit
    length = np.linalg.norm(shift, axis=1)
    shift *= (np.minimum(length, max_shift) / np.where(length > _EPS, length, 1.0))[:, None]
    out[tuple(idx.T)] = shift
    return out


def cut_faces(lo, mask: np.ndarray, interior: np.ndarray) -> np.ndarray:
    """Part voxels with a 6-neighbour inside the shape but not in the part.

    Parameters
    ----------
    lo : (3,) int
        First voxel of the part's box in ``interior``.
    mask : (x, y, z) bool
        The part, cropped to that box.
    interior : (X, Y, Z) bool
        The whole shape's interior.

    Returns
    -------
    (x, y, z) bool, cropped like ``mask``.
    """
    lo = np.asarray(lo, np.int64)
    plo = np.maximum(lo - 1, 0)
    phi = np.minimum(lo + mask.shape + 1, interior.shape)
    other = interior[box_slices(plo, phi - plo)].copy()
    inner = box_slices(lo - plo, mask.shape)
    other[inner] &= ~mask
    return ndimage.binary_dilation(other)[inner] & mask
