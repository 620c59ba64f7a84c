"""Compiled 26-connected labelling for the two loops that label thousands of times.

* :func:`cut_pieces`: the pieces a plane cuts a voxel part into (the convex split's inner
  step, :meth:`lightsq.geometry.mcts._Parts.split`). It labels the 26-connected components on each side of the cut, glues
the pieces under ``min_voxels`` to their largest neighbour across it, and returns each
piece's size and bounding box: what two ``ndimage.label`` calls, a gluing pass and
``ndimage.find_objects`` gave, with the same numbering (components in the raster order
of their first voxels, the near side's first), for a fraction of the time on the
thousands of small parts a search cuts.
* :func:`interior_components`: the components of the still-fillable interior, their
  sizes and depths, which the carving fill asks for before every fit
  (:mod:`lightsq.geometry.fill`); what a bounding box, ``ndimage.label`` and two
  reductions gave. :func:`relabel_box` labels again only the components a carve or a
  skip touched, which the fill keeps between attempts.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

@njit(cache=True, inline="always")
def _root(parent, x):
    while parent[x] != x:
        parent[x] = parent[parent[x]]
        x = parent[x]
    return x


@njit(cache=True)
def _label(m, cut):
    """Components of ``m`` (26-connected, none joined across rows ``cut - 1 | cut`` of
    axis 0), numbered 1..n by the raster order of their first voxels; ``(labels, n)``.

    By runs: each line along the last axis is cut into runs of voxels, and a run joins
    the runs of the four preceding lines (``(i, j-1)``, ``(i-1, j-1..j+1)``) that it
    touches, diagonals included (a union-find over runs, far fewer than voxels). Row
    ``cut`` does not look at row ``cut - 1``.
    """
    X, Y, Z = m.shape
    cap = X * Y * ((Z + 1) // 2) + 1
    r0 = np.empty(cap, np.int64)
    r1 = np.empty(cap, np.int64)
    first = np.zeros(X * Y + 1, np.int64)       # runs of line l: first[l] .. first[l+1]
    n_runs = 0
    for i in range(X):
        for j in range(Y):
            first[i * Y + j] = n_runs
            k = 0
            while k < Z:
                if m[i, j, k]:
                    s = k
                    while k < Z and m[i, j, k]:
                        k += 1
                    r0[n_runs], r1[n_runs] = s, k
                    n_runs += 1
                else:
                    k += 1
    first[X * Y] = n_runs
    parent = np.arange(n_runs)
    for i in range(X):
        for j in range(Y):
            for r in range(first[i * Y + j], first[i * Y + j + 1]):
                for d in range(4):
                    if d == 0:
                        a, b = i, j - 1
                    else:
                        a, b = i - 1, j + d - 2
                    if a < 0 or b < 0 or b >= Y or (a < cut) != (i < cut):
                        continue
                    line = a * Y + b
                    for q in range(first[line], first[line + 1]):
                        if r0[q] > r1[r]:
                            break
                        if r1[q] < r0[r]:
                            continue
                        x, y = _root(parent, r), _root(parent, q)
                        if x != y:
                            parent[max(x, y)] = min(x, y)
    labels = np.zeros((X, Y, Z), np.int32)
    name = np.zeros(n_runs, np.int32)
    n = 0
    for i in range(X):
        for j in range(Y):
            for r in range(first[i * Y + j], first[i * Y + j + 1]):
                root = _root(parent, r)
                if name[root] == 0:
                    n += 1
                    name[root] = n
                for k in range(r0[r], r1[r]):
                    labels[i, j, k] = name[root]
    return labels, n


@njit(cache=True)
def _glue_targets(labels, n, cut, min_voxels):
    """Where each label goes, ``target (n + 1,)``: a piece under ``min_voxels`` to its
    largest neighbour across the cut (ties: the lower label), followed along chains of
    small pieces; the others to themselves."""
    X, Y, Z = labels.shape
    size = np.zeros(n + 1, np.int64)
    for i in range(X):
        for j in range(Y):
            for k in range(Z):
                size[labels[i, j, k]] += 1
    target = np.arange(n + 1)
    small = np.zeros(n + 1, np.bool_)
    any_small = False
    for t in range(1, n + 1):
        if size[t] < min_voxels:
            small[t] = True
            any_small = True
    if not any_small:
        return target
    for j in range(Y):
        for k in range(Z):
            a = labels[cut - 1, j, k]
            if a == 0:
                continue
            for dj in range(-1, 2):
                for dk in range(-1, 2):
                    jj, kk = j - dj, k - dk
                    if jj < 0 or jj >= Y or kk < 0 or kk >= Z:
                        continue
                    b = labels[cut, jj, kk]
                    if b == 0:
                        continue
                    for s, q in ((a, b), (b, a)):
                        if not small[s]:
                            continue
                        cur = target[s]
                        if cur == s or size[q] > size[cur] or (size[q] == size[cur] and q < cur):
                            target[s] = q
    for _ in range(int(math.log2(n + 1)) + 1):
        target = target[target]
    return target


@njit(cache=True)
def _no_boxes(n):
    """``(n + 1, 6)`` boxes ``(lo_x, lo_y, lo_z, hi_x, hi_y, hi_z)``, empty, for
    :func:`_grow`."""
    box = np.empty((n + 1, 6), np.int64)
    box[:, :3] = np.iinfo(np.int64).max
    box[:, 3:] = -1
    return box


@njit(cache=True, inline="always")
def _grow(box, l, x, y, z):
    """Grow box ``l`` to hold voxel ``(x, y, z)`` (``hi`` exclusive)."""
    box[l, 0], box[l, 3] = min(box[l, 0], x), max(box[l, 3], x + 1)
    box[l, 1], box[l, 4] = min(box[l, 1], y), max(box[l, 4], y + 1)
    box[l, 2], box[l, 5] = min(box[l, 2], z), max(box[l, 5], z + 1)


@njit(cache=True)
def cut_pieces(m, cut, min_voxels):
    """The pieces of part ``m`` cut between rows ``cut - 1`` and ``cut`` of axis 0.

    Parameters
    ----------
    m : (X, Y, Z) bool
    cut : int, ``0 < cut < X``
    min_voxels : int
        Pieces under this are glued to their largest neighbour across the cut.

    Returns
    -------
    labels : (X, Y, Z) int32
        Piece labels 1..n (0 outside); glued labels are left empty.
    size : (n + 1,) int64
        Voxels per label after gluing (0 for glued ones; entry 0 unused).
    box : (n + 1, 6) int64
        ``(lo_x, lo_y, lo_z, hi_x, hi_y, hi_z)`` per label, ``hi`` exclusive.
    """
    labels, n = _label(m, cut)
    target = _glue_targets(labels, n, cut, min_voxels)
    glued = np.any(target != np.arange(n + 1))
    X, Y, Z = m.shape
    size = np.zeros(n + 1, np.int64)
    box = _no_boxes(n)
    for i in range(X):
        for j in range(Y):
            for k in range(Z):
                l = labels[i, j, k]
                if l == 0:
                    continue
                if glued:
                    l = target[l]
                    labels[i, j, k] = l
                size[l] += 1
                _grow(box, l, i, j, k)
    return labels, size, box


@njit(cache=True)
def interior_components(carved, skip):
    """The 26-connected components of ``(carved < 0) & ~skip`` inside its bounding box.

    Returns
    -------
    lo, hi : (3,) int64
        The box ``[lo, hi)`` (``hi <= lo`` when there is no interior).
    inside : (a, b, c) bool
        The interior in the box.
    labels : (a, b, c) int32
        Components 1..n, numbered as ``ndimage.label`` numbers them.
    size : (n + 1,) int64
        Voxels per component (entry 0 unused).
    depth : (n + 1,) float64
        The deepest ``-carved`` per component (entry 0 unused).
    """
    X, Y, Z = carved.shape
    lo = np.array([X, Y, Z], np.int64)
    hi = np.zeros(3, np.int64)
    for i in range(X):
        for j in range(Y):
            for k in range(Z):
                if carved[i, j, k] < 0 and not skip[i, j, k]:
                    lo[0], hi[0] = min(lo[0], i), max(hi[0], i + 1)
                    lo[1], hi[1] = min(lo[1], j), max(hi[1], j + 1)
                    lo[2], hi[2] = min(lo[2], k), max(hi[2], k + 1)
    a, b, c = max(hi[0] - lo[0], 0), max(hi[1] - lo[1], 0), max(hi[2] - lo[2], 0)
    inside = np.zeros((a, b, c), np.bool_)
    for i in range(a):
        for j in range(b):
            for k in range(c):
                x, y, z = lo[0] + i, lo[1] + j, lo[2] + k
                inside[i, j, k] = carved[x, y, z] < 0 and not skip[x, y, z]
    labels, n = _label(inside, 0)
    size = np.zeros(n + 1, np.int64)
    depth = np.zeros(n + 1)
    for i in range(a):
        for j in range(b):
            for k in range(c):
                lab = labels[i, j, k]
                if lab:
                    size[lab] += 1
                    depth[lab] = max(depth[lab], -carved[lo[0] + i, lo[1] + j, lo[2] + k])
    return lo, hi, inside, labels, size, depth


@njit(cache=True)
def relabel_box(labels, carved, skip, dead, lo, hi, first_id):
    """Label again, in place, the voxels of the components ``dead`` marks, inside the box
    ``[lo, hi)`` that holds them: the ones still in ``(carved < 0) & ~skip`` get
    components numbered from ``first_id`` by the raster order of their first voxels, the
    others 0. Other components' voxels in the box are left alone (the interior only
    shrinks, so no component can join another).

    Returns ``(n, size, depth, first, box)`` of the new components ``first_id ..
    first_id + n - 1`` (entry 0 unused): voxels, deepest ``-carved``, the flat index of
    the first voxel, and ``(lo_x, lo_y, lo_z, hi_x, hi_y, hi_z)``.
    """
    a, b, c = hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]
    m = np.zeros((a, b, c), np.bool_)
    for i in range(a):
        for j in range(b):
            for k in range(c):
                x, y, z = lo[0] + i, lo[1] + j, lo[2] + k
                lab = labels[x, y, z]
                if lab > 0 and dead[lab]:
                    labels[x, y, z] = 0
                    m[i, j, k] = carved[x, y, z] < 0 and not skip[x, y, z]
    sub, n = _label(m, 0)
    Y, Z = labels.shape[1], labels.shape[2]
    size = np.zeros(n + 1, np.int64)
    depth = np.zeros(n + 1)
    first = np.full(n + 1, -1, np.int64)
    box = _no_boxes(n)
    for i in range(a):
        for j in range(b):
            for k in range(c):
                s = sub[i, j, k]
                if s == 0:
                    continue
                x, y, z = lo[0] + i, lo[1] + j, lo[2] + k
                labels[x, y, z] = first_id + s - 1
                if first[s] < 0:
                    first[s] = (x * Y + y) * Z + z
                size[s] += 1
                depth[s] = max(depth[s], -carved[x, y, z])
                _grow(box, s, x, y, z)
    return n, size, depth, first, box
