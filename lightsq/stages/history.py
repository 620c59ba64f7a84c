"""The merge's part adjacency as an artifact (arrays the stage cache stores)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PartGraph:
    """Adjacency of parts after merging, as arrays (edge ``k`` joins ``u[k]`` and ``v[k]``).

    Attributes
    ----------
    voxels : (P,) int
        Voxel count of each part.
    u, v : (E,) int
    s_curv, s_vol, score : (E,) float
        The merge terms of §3.3.1 for each remaining edge.
    """

    voxels: np.ndarray
    u: np.ndarray
    v: np.ndarray
    s_curv: np.ndarray
    s_vol: np.ndarray
    score: np.ndarray
