"""Compiled kernels of the lattice hull (:mod:`lightsq.geometry.convexity`): the hull
candidates of a part and, for every column ``(x, y)`` of its box, the z-range inside the
hull. The convex split builds thousands of hulls; these loops replace array
formulations with ``(X, Y, facets)`` and per-axis temporaries.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def lattice_in_planes(eq, X, Y, Z, eps, tol):
    """``(X, Y, Z)`` bool: the lattice points of the box inside all planes ``eq`` (the
    direct count, every column against every plane: the reference of
    :func:`lattice_in_hull`).

    ``eq`` rows are ``(a, b, c, d)`` with ``a x + b y + c z + d <= 0`` inside (``tol``
    of slack). Column by column: each plane bounds ``z`` from above (``c > eps``) or below
    (``c < -eps``), or, vertical, keeps or empties the whole column.
    """
    zlo = np.zeros((X, Y))
    zhi = np.full((X, Y), Z - 1.0)
    for x in range(X):
        for y in range(Y):
            for f in range(eq.shape[0]):
                a, b, c, d = eq[f, 0], eq[f, 1], eq[f, 2], eq[f, 3]
                if c > eps:
                    zhi[x, y] = min(zhi[x, y], -(a / c) * x - (b / c) * y - (d - tol) / c)
                elif c < -eps:
                    zlo[x, y] = max(zlo[x, y], -(a / c) * x - (b / c) * y - (d - tol) / c)
                elif a * x + b * y + d > tol:
                    zhi[x, y] = -np.inf                # outside a vertical plane: empty
                    break
    return _fill_columns(zlo, zhi, Z)


@njit(cache=True)
def _fill_columns(zlo, zhi, Z):
    """``(X, Y, Z)`` bool: each column's lattice points from ``zlo`` to ``zhi`` (clamped to
    the box; none when ``zhi`` is ``-inf`` or ``zlo`` is ``+inf``)."""
    X, Y = zlo.shape
    out = np.zeros((X, Y, Z), np.bool_)
    for x in range(X):
        for y in range(Y):
            if zhi[x, y] == -np.inf or zlo[x, y] == np.inf:
                continue
            lo = max(math.ceil(max(zlo[x, y], 0.0) - 1e-7), 0)
            hi = min(math.floor(min(zhi[x, y], Z - 1.0) + 1e-7), Z - 1)
            for z in range(lo, hi + 1):
                out[x, y, z] = True
    return out


@njit(cache=True)
def lattice_in_hull(points, simplices, eq, X, Y, Z, eps, tol):
    """``(X, Y, Z)`` bool: the lattice points of the box inside a convex hull, as
    :func:`lattice_in_planes` gives them, from the hull's triangles.

    Over a column inside the hull's shadow, the lowest upper plane is that of the upper
    facet whose shadow holds the column (the hull is convex), and the highest lower plane
    that of the lower one; so each non-vertical facet bounds only the columns of its own
    shadow, and the work is the shadows' area, not columns times facets. ``points`` are
    the hull's (lattice) points, ``simplices`` its triangles and ``eq`` their planes, as
    :func:`lattice_in_planes` takes them; the shadow tests are exact, since the vertices
    and columns are integers. Columns under no upper or no lower facet are outside.
    """
    zhi = np.full((X, Y), np.inf)
    zlo = np.full((X, Y), -np.inf)
    for f in range(simplices.shape[0]):
        a, b, c, d = eq[f, 0], eq[f, 1], eq[f, 2], eq[f, 3]
        if not (c > eps or c < -eps):
            continue                                   # vertical: bounds no column's z
        i0, i1, i2 = simplices[f, 0], simplices[f, 1], simplices[f, 2]
        x0, y0 = points[i0, 0], points[i0, 1]
        x1, y1 = points[i1, 0], points[i1, 1]
        x2, y2 = points[i2, 0], points[i2, 1]
        area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
        if area == 0.0:
            continue
        xa = max(int(math.ceil(min(x0, min(x1, x2)))), 0)
        xb = min(int(math.floor(max(x0, max(x1, x2)))), X - 1)
        ya = max(int(math.ceil(min(y0, min(y1, y2)))), 0)
        yb = min(int(math.floor(max(y0, max(y1, y2)))), Y - 1)
        for x in range(xa, xb + 1):
            for y in range(ya, yb + 1):
                e0 = (x1 - x) * (y2 - y) - (x2 - x) * (y1 - y)
                e1 = (x2 - x) * (y0 - y) - (x0 - x) * (y2 - y)
                e2 = area - e0 - e1
                if area > 0.0:
                    if e0 < 0.0 or e1 < 0.0 or e2 < 0.0:
                        continue
                elif e0 > 0.0 or e1 > 0.0 or e2 > 0.0:
                    continue
                v = -(a / c) * x - (b / c) * y - (d - tol) / c
                if c > eps:
                    zhi[x, y] = min(zhi[x, y], v)
                else:
                    zlo[x, y] = max(zlo[x, y], v)
    for x in range(X):
        for y in range(Y):
            if zhi[x, y] == np.inf or zlo[x, y] == -np.inf:   # under no upper or lower facet
                zhi[x, y] = -np.inf
    return _fill_columns(zlo, zhi, Z)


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
