"""Which voxel centres lie inside superquadrics, each tested on its own bounding box only.

A primitive covers a small part of a grid, so every mask here is computed on the index box
of the primitive's oriented bounding box (``|R| a`` around ``t``) and written into place.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from . import superquadric as sq
from .grid import Grid


def index_box(params, grid: Grid, pad: float = 0.0):
    """Index box ``[lo, hi)`` of the voxels whose centres may be inside ``params``
    (``(shape, scale, rotation, translation)``) grown by ``pad`` (normalized units)."""
    _, a, R, t = params
    half = np.abs(np.asarray(R)) @ np.asarray(a) + pad
    return grid.index_box(np.asarray(t) - half, np.asarray(t) + half)


def each_inside(params: Iterable, grid: Grid):
    """Yield ``(slices, mask)`` per primitive: its sub-box and the inside mask there
    (primitives entirely off the grid yield nothing)."""
    for p in params:
        lo, hi = index_box(p, grid)
        if any(h <= l for l, h in zip(lo, hi)):
            continue
        shape = tuple(h - l for l, h in zip(lo, hi))
        yield (tuple(slice(l, h) for l, h in zip(lo, hi)),
               sq.inside(grid.centers(lo, hi), *p).reshape(shape))


def union_inside(params: Iterable, grid: Grid) -> np.ndarray:
    """``(r, r, r)`` bool: voxel centres inside at least one primitive."""
    union = np.zeros(grid.shape, dtype=bool)
    for sl, mask in each_inside(params, grid):
        union[sl] |= mask
    return union
