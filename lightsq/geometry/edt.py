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
#: Boxes of at least this many voxels run their lines on all threads (two threads: 1.2x
#: at 16^3, 2x from 24^3 on); smaller ones cost about the parallel launch.
PARALLEL_MIN = 4096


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


@njit(cache=True)
def _envelope_plane(a, x, f, d, v, z):
    """:func:`_envelope` of every line ``a[x, y, :]`` of one plane, in place."""
    Y, Z = a.shape[1], a.shape[2]
    for y in range(Y):
        for k in range(Z):
            f[k] = a[x, y, k]
        _envelope(f[:Z], d[:Z], v, z)
        for k in range(Z):
            a[x, y, k] = d[k]


@njit(cache=True)
def _envelope_lines(a, f, d, v, z):
    """:func:`_envelope` of every line of ``a`` along its last axis, in place (``a`` may be
    a transposed view)."""
    for x in range(a.shape[0]):
        _envelope_plane(a, x, f, d, v, z)


@njit(cache=True, parallel=True)
def _envelope_lines_parallel(a, n):
    """:func:`_envelope_lines` with the planes on all threads, each with its own buffers
    (every line is independent: the result is the same on any thread count)."""
    for x in prange(a.shape[0]):
        _envelope_plane(a, x, np.empty(n), np.empty(n), np.empty(n, np.int64), np.empty(n + 1))


@njit(cache=True)
def squared_edt(features):
    """Squared distance ``(x, y, z)`` float64 from every voxel to the nearest ``True`` voxel
    of ``features`` (``inf`` everywhere when there is none)."""
    X, Y, Z = features.shape
    n = max(X, max(Y, Z))
    out = np.where(features, 0.0, _FAR)
    if X * Y * Z >= PARALLEL_MIN:
        _envelope_lines_parallel(out, n)                        # along z
        _envelope_lines_parallel(out.transpose(0, 2, 1), n)     # along y
        _envelope_lines_parallel(out.transpose(1, 2, 0), n)     # along x
        return out
    f, d = np.empty(n), np.empty(n)
    v, z = np.empty(n, np.int64), np.empty(n + 1)
    _envelope_lines(out, f, d, v, z)
    _envelope_lines(out.transpose(0, 2, 1), f, d, v, z)
    _envelope_lines(out.transpose(1, 2, 0), f, d, v, z)
    return out

