"""The voxel grid over the normalized cube [-1, 1]^3.

Voxel ``(i, j, k)`` has its centre at ``-1 + V (i + 1/2, j + 1/2, k + 1/2)`` with
``V = 2 / resolution``; arrays are indexed ``[i, j, k]`` = ``[x, y, z]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Grid:
    """A cubic grid of ``resolution**3`` voxels spanning ``[-1, 1]^3``."""

    resolution: int = 100

    @property
    def voxel(self) -> float:
        """Voxel edge length ``V``."""
        return 2.0 / self.resolution

    @property
    def shape(self) -> tuple[int, int, int]:
        return (self.resolution,) * 3

    def axis(self) -> np.ndarray:
        """Voxel-centre coordinates along one axis, ``(resolution,)``."""
        return -1.0 + self.voxel * (np.arange(self.resolution) + 0.5)

    def centers(self, lo=(0, 0, 0), hi=None) -> np.ndarray:
        """Centres of the voxels in the index box ``[lo, hi)``, ``(n, 3)`` C-ordered."""
        hi = self.shape if hi is None else hi
        ax = self.axis()
        xs, ys, zs = (ax[lo[d]:hi[d]] for d in range(3))
        X, Y, Z = np.meshgrid(xs, ys, zs, indexing="ij")
        return np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)

    def index_box(self, lo_point, hi_point, pad: int = 0):
        """Index box ``[lo, hi)`` of the voxels whose centres may lie in a point box."""
        lo = np.floor((np.asarray(lo_point) + 1.0) / self.voxel - 0.5).astype(int) - pad
        hi = np.ceil((np.asarray(hi_point) + 1.0) / self.voxel - 0.5).astype(int) + 1 + pad
        lo = np.clip(lo, 0, self.resolution)
        hi = np.clip(hi, 0, self.resolution)
        return tuple(int(v) for v in lo), tuple(int(v) for v in hi)

    def nearest(self, points) -> np.ndarray:
        """Index of the voxel centre nearest each point, ``(n, 3)`` int64 (clipped to the
        grid): the voxel that holds the point."""
        index = np.floor((np.asarray(points, dtype=np.float64) + 1.0) / self.voxel)
        return np.clip(index.astype(np.int64), 0, self.resolution - 1)

    def point_of(self, index) -> np.ndarray:
        """Centre of voxel ``index`` (``(3,)`` or ``(n, 3)`` integer indices)."""
        return -1.0 + self.voxel * (np.asarray(index, dtype=np.float64) + 0.5)
