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


def line_extremes(mask):
    """Voxels that are the first or last of the part on each of their x-, y- and z-lines.

    Returns their indices ``(m, 3)`` int64 in C order.
    """
    count = np.zeros(mask.shape, np.uint8)
    for bit, axes in ((1, (0, 1, 2)), (2, (0, 2, 1)), (4, (1, 2, 0))):
        _mark_line_ends(mask.transpose(axes), count.transpose(axes), bit)
    return np.argwhere(count == 7)
