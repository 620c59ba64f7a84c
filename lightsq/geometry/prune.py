"""Adaptive residual pruning (§3.4): classify fill candidates from the SDF update history.

A fill candidate is the maximal inscribed sphere of a remaining TSDF component. Of the
voxels it covers, some were never updated by an earlier primitive ("untouched") and the
others were updated (carved, Eq. 6) by one or more earlier primitives:

* **main**: more than ``p_main`` of its voxels untouched (an unfitted region);
* **connector**: more than ``p_connector`` updated, by more than one main primitive;
* **offcut**: more than ``p_offcut`` updated by exactly one main primitive. A candidate
  updated only by non-main primitives also counts as an offcut.

With the paper's 50 % for all three the categories are exhaustive; with other values a
candidate that is neither main nor connector is an offcut (the least protected category),
which keeps the classification total. A candidate is discarded when its inscribed radius
(from the full SDF, not the ±tau TSDF) is below its category's threshold.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MAIN, CONNECTOR, OFFCUT = "main", "connector", "offcut"


@dataclass(frozen=True)
class PruneConfig:
    """Thresholds in voxels (Appendix: T_M = V, T_C = 1.5 V, T_O = 2.5 V, P = 50 %)."""

    p_main: float = 0.5
    p_connector: float = 0.5
    p_offcut: float = 0.5
    t_main: float = 1.0
    t_connector: float = 1.5
    t_offcut: float = 2.5

    def threshold(self, category: str) -> float:
        return {MAIN: self.t_main, CONNECTOR: self.t_connector, OFFCUT: self.t_offcut}[category]


def classify(untouched: float, carvers, is_main, cfg: PruneConfig) -> str:
    """Category of one candidate.

    Parameters
    ----------
    untouched : float
        Share of the sphere's voxels no earlier primitive updated.
    carvers : iterable of int
        Ids of the earlier primitives that updated some of its voxels.
    is_main : callable
        ``is_main(id) -> bool`` for those earlier primitives.
    """
    if untouched > cfg.p_main:
        return MAIN
    updated = 1.0 - untouched
    mains = sum(1 for c in set(carvers) if is_main(c))
    if mains > 1 and updated > cfg.p_connector:
        return CONNECTOR
    return OFFCUT


def keep(category: str, radius_voxels: float, cfg: PruneConfig) -> bool:
    """Whether a candidate of ``category`` with this inscribed radius survives."""
    return radius_voxels >= cfg.threshold(category)


def prune_history(history, fixed_main: set, voxel: float, cfg: PruneConfig):
    """Classify every accepted fill candidate of a history, in fill order.

    Parameters
    ----------
    history : FillHistory-like
        Arrays ``radius``, ``primitive``, ``untouched`` and the sparse carver table
        ``carver_row``, ``carver_id``.
    fixed_main : set of int
        Ids that are main whatever the history says (block and regrow primitives).
    voxel : float
        Voxel size; radii are compared in voxels.

    Returns
    -------
    categories : dict id -> category (accepted candidates only)
    kept : set of ids that survive
    """
    carvers_of = {}
    for row, cid in zip(np.asarray(history.carver_row), np.asarray(history.carver_id)):
        carvers_of.setdefault(int(row), []).append(int(cid))
    main = set(fixed_main)
    categories, kept = {}, set()
    for row, pid in enumerate(np.asarray(history.primitive)):
        if pid < 0:
            continue
        cat = classify(float(history.untouched[row]), carvers_of.get(row, ()),
                       main.__contains__, cfg)
        categories[int(pid)] = cat
        if keep(cat, float(history.radius[row]) / voxel, cfg):
            kept.add(int(pid))
            if cat == MAIN:
                main.add(int(pid))
    return categories, kept
