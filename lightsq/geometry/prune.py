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

"Updated by" means every primitive whose carving changed a voxel's value, not only the
last one: a voxel carved by a main primitive and then again by a small offcut still
counts its main updater. Pruning after the fill (:func:`prune_history`) treats a
discarded primitive as if it had never carved, as skipping it inside the loop (the
paper's mode) would: the voxels only it updated read as untouched and it is nobody's
updater. This approximates the loop; the components after it were still found in an SDF
it had carved.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .history import FillHistory
from .occupancy import each_inside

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


def sphere_updates(groups, voxels: int, ignore=frozenset()):
    """Untouched share and updaters of a sphere from its voxel groups.

    Parameters
    ----------
    groups : iterable of (frozenset of int, int)
        The sphere's updated voxels grouped by the set of primitives that updated them.
    voxels : int
        Voxels the sphere covers.
    ignore : set of int
        Primitives treated as never having carved (discarded ones).

    Returns
    -------
    untouched : float
    carvers : set of int
    """
    touched, carvers = 0, set()
    for members, n in groups:
        counted = members - ignore
        if counted:
            touched += n
            carvers |= counted
    return (1.0 - touched / voxels if voxels else 1.0), carvers


def prune_history(history: FillHistory, fixed_main: set, voxel: float, cfg: PruneConfig,
                  forget_discarded: bool = True):
    """Classify every accepted fill candidate of a history, in fill order.

    With ``forget_discarded`` the primitives discarded so far are nobody's updaters (see
    the module docstring), so each decision depends on the ones before it, as in the fill
    loop; without, every primitive that carved counts (classification only, nothing gets
    dropped: the "w/o pruning" labels).

    Parameters
    ----------
    history : FillHistory
        The fill's attempts: their ``radius``, ``primitive`` and ``sphere_voxels``, and
        (``groups()``) each row's updated voxels grouped by their set of updaters.
    fixed_main : set of int
        Ids that are main whatever the history says (block and regrow primitives).
    voxel : float
        Voxel size; radii are compared in voxels.

    Returns
    -------
    categories : dict id -> category (accepted candidates only)
    kept : set of ids that survive
    """
    groups_of = history.groups()
    main, discarded = set(fixed_main), set()
    categories, kept = {}, set()
    for row, pid in enumerate(np.asarray(history.primitive)):
        if pid < 0:
            continue
        untouched, carvers = sphere_updates(groups_of.get(row, ()),
                                            int(history.sphere_voxels[row]), discarded)
        cat = classify(untouched, carvers, main.__contains__, cfg)
        categories[int(pid)] = cat
        if keep(cat, float(history.radius[row]) / voxel, cfg):
            kept.add(int(pid))
            if cat == MAIN:
                main.add(int(pid))
        elif forget_discarded:
            discarded.add(int(pid))
    return categories, kept


def part_purity(params, parts: np.ndarray, grid) -> float:
    """Largest share of a primitive's inside voxels (those in some part) in one part
    (1.0 when it covers none): below the structure benchmark's 0.9 it straddles a cut."""
    for sl, inside in each_inside([params], grid):
        labels = parts[sl][inside]
        labels = labels[labels >= 0]
        if len(labels):
            return float(np.bincount(labels).max() / len(labels))
    return 1.0


def straddling(history: FillHistory, params_of: dict, parts: np.ndarray, grid,
               thin_radius: float, purity: float) -> set:
    """Ids of ``params_of`` (id -> params) whose inscribed radius in ``history`` is below
    ``thin_radius`` voxels and that have less than ``purity`` of their voxels in one part."""
    radius = {int(pid): float(r) / grid.voxel
              for pid, r in zip(np.asarray(history.primitive), np.asarray(history.radius))
              if pid >= 0}
    return {pid for pid, params in params_of.items()
            if radius.get(pid, np.inf) < thin_radius
            and part_purity(params, parts, grid) < purity}
