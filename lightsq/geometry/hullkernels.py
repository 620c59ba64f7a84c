"""Compiled kernels of the lattice hull (:mod:`lightsq.geometry.convexity`): the hull
candidates of a part and, for every column ``(x, y)`` of its box, the z-range inside all
facet planes. The convex split builds thousands of hulls; these loops replace array
formulations with ``(X, Y, facets)`` and per-axis temporaries.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def lattice_in_planes(eq, X, Y, Z, eps, tol):
    """``(X, Y, Z)`` bool: the lattice points of the box inside all planes ``eq``.

    ``eq`` rows are ``(a, b, c, d)`` with ``a x + b y + c z + d <= 0`` inside (``tol``
    of slack). Column by column: each plane bounds ``z`` from above (``c > eps``) or below
    (``c < -eps``), or, vertical, keeps or empties the whole column.
    """
    out = np.zeros((X, Y, Z), np.bool_)
    for x in range(X):
        for y in range(Y):
            zlo, zhi = 0.0, Z - 1.0
            empty = False
            for f in range(eq.shape[0]):
                a, b, c, d = eq[f, 0], eq[f, 1], eq[f, 2], eq[f, 3]
                if c > eps:
                    zhi = min(zhi, -(a / c) * x - (b / c) * y - (d - tol) / c)
                elif c < -eps:
                    zlo = max(zlo, -(a / c) * x - (b / c) * y - (d - tol) / c)
                elif a * x + b * y + d > tol:
                    empty = True
            if empty:
                continue
            for z in range(max(math.ceil(zlo - 1e-7), 0), min(math.floor(zhi + 1e-7), Z - 1) + 1):
                out[x, y, z] = True
    return out


@njit(cache=True)
def _mark_line_ends(mask, count, bit):
    """Add ``bit`` to ``count`` at the first and last part voxel of every line along the
    last axis (``mask`` and ``count`` may be transposed views)."""
    X, Y, Z = mask.shape
    for x in range(X):
        for y in range(Y):
            first, last = -1, -1
            for z in range(Z):
                if mask[x, y, z]:
                    if first < 0:
                        first = z
                    last = z
            if first >= 0:
                count[x, y, first] += bit
                if last != first:
                    count[x, y, last] += bit


@njit(cache=True)
def _ray_hits(mask, x, y, z, dx, dy, dz):
    """Whether a part voxel lies on the ray from ``(x, y, z)`` along ``d``, itself excluded."""
    X, Y, Z = mask.shape
    x, y, z = x + dx, y + dy, z + dz
    while 0 <= x < X and 0 <= y < Y and 0 <= z < Z:
        if mask[x, y, z]:
            return True
        x, y, z = x + dx, y + dy, z + dz
    return False


@njit(cache=True)
def _ends_of_diagonals(mask, idx, directions):
    """Of the voxels ``idx`` (m, 3), those not strictly inside the part's run along any of
    ``directions``."""
    keep = np.ones(idx.shape[0], np.bool_)
    for i in range(idx.shape[0]):
        x, y, z = idx[i, 0], idx[i, 1], idx[i, 2]
        for n in range(directions.shape[0]):
            dx, dy, dz = directions[n, 0], directions[n, 1], directions[n, 2]
            if _ray_hits(mask, x, y, z, dx, dy, dz) and _ray_hits(mask, x, y, z, -dx, -dy, -dz):
                keep[i] = False
                break
    return keep


#: The 13 lattice directions up to sign: the axes, the face and the space diagonals.
DIRECTIONS = np.array([d for d in np.ndindex(3, 3, 3)], np.int64) - 1
DIRECTIONS = DIRECTIONS[[tuple(d) > (0, 0, 0) for d in DIRECTIONS]]
_DIAGONALS = DIRECTIONS[np.count_nonzero(DIRECTIONS, axis=1) > 1]


def line_extremes(mask):
    """Voxels that are the first or last of the part on every lattice line through them
    along the 13 :data:`DIRECTIONS`: a superset of the hull's vertices (a vertex is never
    between two points of the set), far smaller than the axis-line extremes on round
    parts. The axis lines are swept first; the diagonals are walked from their survivors.

    Returns their indices ``(m, 3)`` int64 in C order.
    """
    count = np.zeros(mask.shape, np.uint8)
    for bit, axes in ((1, (0, 1, 2)), (2, (0, 2, 1)), (4, (1, 2, 0))):
        _mark_line_ends(mask.transpose(axes), count.transpose(axes), bit)
    idx = np.argwhere(count == 7)
    return idx[_ends_of_diagonals(mask, idx, _DIAGONALS)]
