"""The raw SDF update history a fill leaves for residual pruning (§3.4)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class FillHistory:
    """One row per component the fill visited (accepted or not).

    Attributes
    ----------
    center : (k, 3) float
        Centre of the component's maximal inscribed sphere.
    radius : (k,) float
        Its radius: the full-SDF depth of the deepest voxel.
    component_voxels : (k,) int
    primitive : (k,) int
        Id of the primitive fitted there, or -1 when the fit was rejected or pruned.
    pruned : (k,) bool
        Skipped by in-loop pruning (the fill's exact-paper mode), never fitted.
    untouched : (k,) float
        Share of the sphere's voxels that no earlier primitive had carved.
    carver_row, carver_id, carver_voxels : (m,) int
        Sparse table: sphere ``carver_row`` had ``carver_voxels`` voxels carved by
        primitive ``carver_id``.
    """

    center: np.ndarray
    radius: np.ndarray
    component_voxels: np.ndarray
    primitive: np.ndarray
    pruned: np.ndarray
    untouched: np.ndarray
    carver_row: np.ndarray
    carver_id: np.ndarray
    carver_voxels: np.ndarray

    @staticmethod
    def from_attempts(attempts) -> "FillHistory":
        """Pack :class:`lightsq.geometry.fill.Attempt` records into arrays."""
        rows, ids, counts = [], [], []
        for k, a in enumerate(attempts):
            for idx, c in sorted(a.sphere_carvers.items()):
                rows.append(k)
                ids.append(idx)
                counts.append(c)
        return FillHistory(
            center=np.array([a.center for a in attempts], dtype=np.float64).reshape(-1, 3),
            radius=np.array([a.radius for a in attempts], dtype=np.float64),
            component_voxels=np.array([a.component_voxels for a in attempts], dtype=np.int64),
            primitive=np.array([a.primitive for a in attempts], dtype=np.int64),
            pruned=np.array([a.pruned for a in attempts], dtype=bool),
            untouched=np.array([a.sphere_untouched for a in attempts], dtype=np.float64),
            carver_row=np.array(rows, dtype=np.int64),
            carver_id=np.array(ids, dtype=np.int64),
            carver_voxels=np.array(counts, dtype=np.int64),
        )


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
