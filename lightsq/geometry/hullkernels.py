"""Compiled kernel of the lattice-hull count (:func:`lightsq.geometry.convexity._hull_mask`).

For every column ``(x, y)`` of a part's box, the z-range inside all facet planes of the
hull: the same arithmetic as the array formulation, without its ``(X, Y, facets)``
temporaries (the convex split builds thousands of hulls).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def column_bounds(eq, X, Y, Z, eps, tol):
    """Inclusive z-ranges ``(lo, hi)``, ``(X, Y)`` int64 each, inside the planes ``eq``.

    ``eq`` rows are ``(a, b, c, d)`` with ``a x + b y + c z + d <= 0`` inside. An empty
    column has ``hi < lo``.
    """
    lo = np.zeros((X, Y), np.int64)
    hi = np.empty((X, Y), np.int64)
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
            lo[x, y] = math.ceil(zlo - 1e-7)
            hi[x, y] = -1 if empty else math.floor(zhi + 1e-7)
    return lo, hi
