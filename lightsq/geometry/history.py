"""The raw SDF update history a fill leaves for residual pruning (§3.4).

The carving fill (:mod:`.fill`) records its attempts; :func:`FillHistory.from_attempts`
packs them into arrays (an artifact the stage cache stores), which
:func:`.prune.prune_history` classifies and the missed-volume metric reads.
"""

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
    sphere_voxels : (k,) int
        Voxels the sphere covers.
    group_row, group_voxels : (g,) int
        Sparse table of the spheres' updated voxels: group ``j`` holds ``group_voxels[j]``
        voxels of sphere ``group_row[j]`` that the same set of primitives had updated.
    member_group, member_id : (m,) int
        That set: primitive ``member_id`` updated the voxels of group ``member_group``.
    reason : (k,) str
        Why the attempt was rejected (see :data:`.fill.REASONS`; "" when
        it was accepted).
    unfilled : (r, r, r) uint8
        Per voxel, the index into ``REASONS`` of why the fill left it unfilled: the
        rejection of the ball it lay in, or the rule or limit that left its component (0:
        not left by a rejection, e.g. filled or carved).
    """

    center: np.ndarray
    radius: np.ndarray
    component_voxels: np.ndarray
    primitive: np.ndarray
    pruned: np.ndarray
    sphere_voxels: np.ndarray
    group_row: np.ndarray
    group_voxels: np.ndarray
    member_group: np.ndarray
    member_id: np.ndarray
    reason: np.ndarray
    unfilled: np.ndarray

    @staticmethod
    def from_attempts(attempts, unfilled: np.ndarray) -> "FillHistory":
        """Pack :class:`.fill.Attempt` records and the fill's ``unfilled``
        map into arrays."""
        rows, counts, member_group, member_id = [], [], [], []
        for k, a in enumerate(attempts):
            for members, n in a.sphere_groups:
                for m in sorted(members):
                    member_group.append(len(rows))
                    member_id.append(m)
                rows.append(k)
                counts.append(n)
        return FillHistory(
            center=np.array([a.center for a in attempts], dtype=np.float64).reshape(-1, 3),
            radius=np.array([a.radius for a in attempts], dtype=np.float64),
            component_voxels=np.array([a.component_voxels for a in attempts], dtype=np.int64),
            primitive=np.array([a.primitive for a in attempts], dtype=np.int64),
            pruned=np.array([a.pruned for a in attempts], dtype=bool),
            sphere_voxels=np.array([a.sphere_voxels for a in attempts], dtype=np.int64),
            group_row=np.array(rows, dtype=np.int64),
            group_voxels=np.array(counts, dtype=np.int64),
            member_group=np.array(member_group, dtype=np.int64),
            member_id=np.array(member_id, dtype=np.int64),
            reason=np.array([a.reason for a in attempts], dtype=str),
            unfilled=np.asarray(unfilled, dtype=np.uint8),
        )

    def groups(self) -> dict:
        """The group tables unpacked: row -> ``[(frozenset of updaters, voxels), ...]``."""
        members = {}
        for g, cid in zip(self.member_group.tolist(), self.member_id.tolist()):
            members.setdefault(g, set()).add(cid)
        rows = {}
        for g, (row, n) in enumerate(zip(self.group_row.tolist(), self.group_voxels.tolist())):
            rows.setdefault(row, []).append((frozenset(members.get(g, ())), n))
        return rows
