"""Exact squared Euclidean distance transform of a voxel mask, compiled.

The convex split measures the Hausdorff term of hundreds of parts per mesh by a distance
transform of each part's box (:func:`lightsq.geometry.convexity._max_distance`); SciPy's
transform builds a feature transform first and costs ~3x this separable one.

Felzenszwalb and Huttenlocher's algorithm (*Distance Transforms of Sampled Functions*,
2012): the squared distance is separable, so three passes of the 1-D lower envelope of
parabolas, one per axis, give it exactly (integer squared distances, exact in float64).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

_FAR = np.inf


@njit(cache=True)
def _envelope(f, d, v, z):
    """``d[q] = min_p (q - p)^2 + f[p]`` over the finite ``f[p]`` (``inf`` if none)."""
    n = f.shape[0]
    k = -1
    for q in range(n):
        fq = f[q]
        if fq == _FAR:
            continue
        if k < 0:
            k = 0
            v[0] = q
            z[0] = -_FAR
            z[1] = _FAR
            continue
        while True:
            p = v[k]
            s = ((fq + q * q) - (f[p] + p * p)) / (2.0 * (q - p))
            if s <= z[k]:
                k -= 1
                if k < 0:
                    break
            else:
                break
        k += 1
        v[k] = q
        z[k] = -_FAR if k == 0 else s
        z[k + 1] = _FAR
    if k < 0:
        for q in range(n):
            d[q] = _FAR
        return
    j = 0
    for q in range(n):
        while z[j + 1] < q:
            j += 1
        p = v[j]
        d[q] = (q - p) * (q - p) + f[p]


@njit(cache=True, parallel=True)
def _envelope_lines(a):
    """:func:`_envelope` of every line of ``a`` along its last axis, in place (``a`` may be
    a transposed view); the planes ``a[x]`` in parallel, each line on its own."""
    X, Y, Z = a.shape
    for x in prange(X):
        f, d = np.empty(Z), np.empty(Z)
        v, z = np.empty(Z, np.int64), np.empty(Z + 1)
        for y in range(Y):
            for k in range(Z):
                f[k] = a[x, y, k]
            _envelope(f, d, v, z)
            for k in range(Z):
                a[x, y, k] = d[k]


@njit(cache=True)
def squared_edt(features):
    """Squared distance ``(x, y, z)`` float64 from every voxel to the nearest ``True`` voxel
    of ``features`` (``inf`` everywhere when there is none)."""
    out = np.where(features, 0.0, _FAR)
    _envelope_lines(out)                        # along z
    _envelope_lines(out.transpose(0, 2, 1))     # along y
    _envelope_lines(out.transpose(1, 2, 0))     # along x
    return out
