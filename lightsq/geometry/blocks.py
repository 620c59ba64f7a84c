"""Block and regrow (§3.3.2 steps 1-2): one superquadric per convex part, then refit each
against the whole shape carved by all the others (Eq. 7).
"""

from __future__ import annotations

import numpy as np

from . import edt
from . import superquadric as sq
from .carve import carve_box, carve_into
from .fit import Field, FitConfig, SQState, box_of, fit_superquadric, moment_init
from .grid import Grid
from .occupancy import union_inside


def part_sdf(labels: np.ndarray, sdf: np.ndarray, grid: Grid, label: int, pad: int = 8):
    """SDF of one part seen as its own occupancy grid, on the part's padded index box.

    The part's voxels are the interior; the signed Euclidean distance transform of that
    occupancy (voxel centres, minus half a voxel so the zero level sits on voxel faces) is
    intersected with the shape's own SDF (``max``), which keeps the sub-voxel accuracy of
    the real surface where the part touches it and puts the cut faces at the part border.

    Returns
    -------
    values : (a, b, c) float32
    lo, hi : index box of ``values`` in the full grid
    """
    idx = np.nonzero(labels == label)
    lo = np.maximum(np.min(idx, axis=1) - pad, 0)
    hi = np.minimum(np.max(idx, axis=1) + 1 + pad, grid.resolution)
    sl = tuple(slice(a, b) for a, b in zip(lo, hi))
    mask = labels[sl] == label
    # SciPy's distance_transform_edt, exactly; but for a part filling its whole box (no
    # background voxel): inf here, where SciPy gives meaningless finite distances, so the
    # shape's own SDF decides there.
    inside = np.sqrt(edt.squared_edt(~mask))
    outside = np.sqrt(edt.squared_edt(mask))
    occ = np.where(mask, -(inside - 0.5), outside - 0.5) * grid.voxel
    return np.maximum(occ, sdf[sl]).astype(np.float32), tuple(lo), tuple(hi)


def _covers(field: Field, state: SQState, min_voxels: int) -> bool:
    pts, vals, _ = field.box(*box_of(state, field.grid.voxel))
    cov = sq.inside(pts, *state.params()) if len(pts) else np.zeros(0, bool)
    return int(np.count_nonzero(cov & (vals < 0))) >= min_voxels


def _part_iou(part: np.ndarray, states, grid: Grid) -> float:
    """Voxel IoU of the union of ``states`` (none: 0) and the mask ``part``, on the grid
    (volume off the grid does not count)."""
    union = union_inside((s.params() for s in states), grid)
    return np.count_nonzero(union & part) / max(np.count_nonzero(union | part), 1)


def block_fit(labels: np.ndarray, sdf: np.ndarray, grid: Grid, cfg: FitConfig,
              min_voxels: int = 20, min_part_iou: float = 0.0, settle_ties: bool = False,
              pieces: np.ndarray | None = None, split_below: float = 0.0):
    """Fit one superquadric (K = 1) to each part on that part's own SDF, or one to each of
    its pieces (``split_below``).

    Parts are visited largest first; a part whose fit covers fewer than ``min_voxels`` of
    its voxels, or matches the part with a voxel IoU below ``min_part_iou``, gets no
    primitive ("at most K"): the fill stage takes care of it. One superquadric cannot
    stand for a part the split left far from convex, and its moment start, which the fit
    only improves, is not tried instead. ``settle_ties`` is :func:`moment_init`'s.

    ``pieces`` (the split's parts before merging, each inside one of ``labels``' parts)
    undoes a merge one superquadric cannot follow: a part of two or more pieces whose fit
    matches it with a voxel IoU below ``split_below`` is fitted piece by piece instead, one
    superquadric per piece (largest first, each on its own SDF, each held to
    ``min_voxels`` but not to ``min_part_iou``), when together they match it better (a
    part ``min_part_iou`` turned down included). The merge scores continuity and convexity
    (§3.3.1), not whether one primitive can stand for the result: a near-convex CAD body
    merged whole gets an ellipsoid inside it, and the fill tiles the shell between that and
    the flat faces with dozens of slivers.

    Returns
    -------
    list of (shape, scale, rotation, translation) and the part label of each (a piece's
    primitive carries its merged part's label)
    """
    canvas = np.full(grid.shape, 10.0 * grid.voxel, dtype=np.float32)
    splittable = (_multi_piece(labels, pieces) if pieces is not None and split_below > 0
                  else set())
    found, owners = [], []
    for label in _largest_first(labels):
        state = _fit_part(labels, label, sdf, grid, canvas, cfg, min_voxels, settle_ties)
        states = [] if state is None else [state]
        if min_part_iou > 0 or label in splittable:  # scored only where a rule reads it
            part = labels == label
            iou = _part_iou(part, states, grid)
            if iou < min_part_iou:
                states = []
            if label in splittable and iou < split_below:
                split = _fit_pieces(part, pieces, sdf, grid, canvas, cfg, min_voxels,
                                    settle_ties)
                if len(split) > 1 and _part_iou(part, split, grid) > iou:
                    states = split
        found += [s.params() for s in states]
        owners += [label] * len(states)
    return found, owners


def _multi_piece(labels: np.ndarray, pieces: np.ndarray) -> set[int]:
    """The labels of ``labels``' parts that hold more than one piece of ``pieces``."""
    both = (labels >= 0) & (pieces >= 0)
    base = max(int(pieces.max()) + 1, 1)
    pairs = np.unique(labels[both].astype(np.int64) * base + pieces[both])
    owners, n = np.unique(pairs // base, return_counts=True)
    return {int(label) for label in owners[n > 1]}


def _fit_part(labels, label, sdf, grid, canvas, cfg, min_voxels, settle_ties):
    """One superquadric fitted to part ``label`` on its own SDF (``canvas``: scratch, all
    exterior on entry and exit), or None when it covers fewer than ``min_voxels``."""
    values, lo, hi = part_sdf(labels, sdf, grid, label)
    sl = tuple(slice(a, b) for a, b in zip(lo, hi))
    canvas[sl] = values
    field = Field(canvas, grid)
    pts = grid.centers(lo, hi)
    flat = values.reshape(-1)
    k = int(np.argmin(flat))
    init = moment_init(pts[flat < 0], pts[k], float(-flat[k]), grid.voxel, reach=np.inf,
                       settle_ties=settle_ties)
    state = fit_superquadric(field, init, cfg)
    if not _covers(field, state, min_voxels):
        state = init if _covers(field, init, min_voxels) else None
    canvas[sl] = 10.0 * grid.voxel
    return state


def _fit_pieces(mask, pieces, sdf, grid, canvas, cfg, min_voxels, settle_ties):
    """One superquadric per piece of ``pieces`` inside ``mask``, largest piece first."""
    states = (_fit_part(pieces, piece, sdf, grid, canvas, cfg, min_voxels, settle_ties)
              for piece in _largest_first(pieces[mask]))
    return [s for s in states if s is not None]


def _largest_first(labels: np.ndarray) -> list[int]:
    """The labels (>= 0) in ``labels``, most voxels first (ties: the smaller label)."""
    ids, counts = np.unique(labels[labels >= 0], return_counts=True)
    return ids[np.lexsort((ids, -counts))].tolist()


def regrow(block, sdf: np.ndarray, grid: Grid, cfg: FitConfig, min_voxels: int = 20):
    """Eq. (7): refit each block primitive against the shape carved by all the others.

    Primitive ``i`` starts from its block state; the target is the SDF carved by the
    already regrown ``0..i-1`` in their new state and the not yet regrown ``i+1..N-1`` in
    their block state. A refit that no longer covers ``min_voxels`` interior voxels keeps
    its block state.

    Returns
    -------
    params : list of (shape, scale, rotation, translation)
    regrown : list of bool, whether each primitive took its regrown state
    carved : (r, r, r) float32, the SDF carved by all final primitives
    owner : (r, r, r) int32, index of the primitive that carved each voxel (-1: none)
    """
    current = list(block)
    regrown = [False] * len(current)
    base = np.asarray(sdf, dtype=np.float32)
    target = base.copy()
    for params in current[1:]:
        carve_into(target, grid, params)
    for i in range(len(current)):
        if i > 0:
            # From "all but i-1" to "all but i": only the boxes of i-1 (as regrown) and of
            # i change; each is reset and carved again by everyone else, in order.
            for lo, hi in (carve_box(grid, current[i - 1]), carve_box(grid, current[i])):
                sl = tuple(slice(a, b) for a, b in zip(lo, hi))
                target[sl] = base[sl]
                for j, params in enumerate(current):
                    if j != i:
                        carve_into(target, grid, params, within=(lo, hi))
        field = Field(target, grid)
        s, a, R, t = current[i]
        state = fit_superquadric(field, SQState(np.array(s), np.log(a), np.array(R), np.array(t)), cfg)
        if _covers(field, state, min_voxels):
            current[i] = state.params()
            regrown[i] = True
    carved = base.copy()
    owner = np.full(grid.shape, -1, np.int32)
    for i, params in enumerate(current):
        carve_into(carved, grid, params, owner, i)
    return current, regrown, carved, owner

