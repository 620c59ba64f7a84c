"""Where the missed volume goes: the input's interior voxels no primitive covers, by cause
and by local thickness, each as a share of the interior.

Causes
------
Every missed voxel gets the first cause that applies, in this order:

* ``budget``: a primitive the budget dropped or merged away covered it;
* ``pruned``: a primitive the prune node removed covered it (before pruning);
* ``clearance``: it lies within ``clearance`` voxels of a final primitive: the room the
  carving (Eq. 6) leaves beside an accepted primitive, where later components are too
  thin to fill. It comes before the fill's own reasons since the carving is what left
  those slivers;
* the fill's reason for leaving it (:data:`lightsq.geometry.fill.REASONS`): a rejected fit
  (``new_voxels``, ``precision``, ``volume``), in-loop pruning (counted as ``pruned``), a
  component below ``min_component_voxels`` (``size``) or ``min_radius`` (``radius``), or
  the limit that stopped the loop (``max_primitives``, ``max_attempts``, ``max_failures``);
* ``not_covered``: none of these (every missed voxel, for a pipeline without a fill
  history).

Local thickness
---------------
The local thickness of an interior voxel is the diameter of the largest ball inside the
shape that contains it (Hildebrand and Rüegsegger's definition): a ball of radius ``r``
centred at ``c`` lies inside when the SDF depth at ``c`` is at least ``r``, so the voxels
of local thickness ``≥ 2 r`` are the centres of depth ``≥ r`` grown by ``r`` (the
morphological opening by a ball of radius ``r``; one Euclidean distance transform). Bins:
thinner than 2 V, 2-4 V, thicker.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

#: Local-thickness bins, thinnest first: below 2 V, 2 V to 4 V, 4 V and more.
THICKNESS_BINS = ("under_2V", "2V_to_4V", "over_4V")


def thickness_bins(sdf: np.ndarray, voxel: float) -> np.ndarray:
    """Local-thickness bin of every voxel (see the module docstring).

    Parameters
    ----------
    sdf : (r, r, r) float
        Full SDF, negative inside.
    voxel : float
        Voxel size.

    Returns
    -------
    (r, r, r) int8
        Index into :data:`THICKNESS_BINS` (meaningful on interior voxels).
    """
    depth = -np.asarray(sdf, dtype=np.float64) / voxel
    bins = np.zeros(depth.shape, np.int8)
    for k, radius in enumerate((1.0, 2.0), start=1):
        centres = depth >= radius
        if not centres.any():
            break
        bins[ndimage.distance_transform_edt(~centres) <= radius] = k
    return bins


def missed_volume(interior: np.ndarray, counts: np.ndarray, sdf: np.ndarray, voxel: float,
                  causes=(), unfilled=None, reasons=(), clearance: float | None = None) -> dict:
    """The missed interior voxels by cause and by thickness, as shares of the interior.

    Parameters
    ----------
    interior : (r, r, r) bool
        The input's interior voxels.
    counts : (r, r, r) int
        How many final primitives cover each voxel.
    sdf : (r, r, r) float
        Full SDF (for the thickness).
    voxel : float
    causes : sequence of (str, (r, r, r) bool)
        Named masks tried first, in order (``budget``, ``pruned``).
    unfilled : (r, r, r) uint8, optional
        The fill's reason codes, indices into ``reasons``; 0 is no reason.
    reasons : sequence of str
    clearance : float, optional
        Voxels within this many voxels of a final primitive are ``clearance``; ``None``:
        no such cause.

    Returns
    -------
    dict
        ``{"total": float, "by_cause": {cause: float}, "by_thickness": {bin: float}}``;
        ``by_cause`` holds every cause that applies here (zeros too), and both breakdowns
        sum to ``total``.
    """
    interior = np.asarray(interior, dtype=bool)
    missed = interior & (np.asarray(counts) == 0)
    n = max(int(np.count_nonzero(interior)), 1)
    left = missed.copy()
    by_cause: dict[str, int] = {}

    def take(name: str, mask: np.ndarray) -> None:
        hit = left & mask
        by_cause[name] = by_cause.get(name, 0) + int(np.count_nonzero(hit))
        left[hit] = False

    for name, mask in causes:
        take(name, mask)
    if clearance is not None:
        free = np.asarray(counts) == 0
        take("clearance", ndimage.distance_transform_edt(free) <= clearance if not free.all()
             else np.zeros_like(free))
    if unfilled is not None:
        for code, name in enumerate(reasons):
            if name:
                take(name, unfilled == code)
    take("not_covered", left)
    bins = thickness_bins(sdf, voxel)[missed]
    by_thickness = {b: int(np.count_nonzero(bins == k)) / n for k, b in enumerate(THICKNESS_BINS)}
    return {"total": int(np.count_nonzero(missed)) / n,
            "by_cause": {k: v / n for k, v in by_cause.items()},
            "by_thickness": by_thickness}
