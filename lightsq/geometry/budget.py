"""A primitive budget: at most K superquadrics, chosen greedily by the IoU each step costs.

Each step removes one primitive, either by dropping it or by merging two neighbours into
one refitted superquadric, and takes the candidate that lowers the voxel IoU against the
shape's interior least (ties: drops before merges, then the lower ids). The loop goes on
while more than K primitives are left, and past that while some step raises the IoU (a
primitive that covers mostly exterior), so a larger budget never scores lower along the
same path. With an allowance ``max_iou_loss`` it goes on past K as long as the steps
taken there cost at most that much in all (the IoU they lose, and the overlap they add
when that is priced): a compaction by the fidelity it may cost rather than by a count,
which follows each shape's own redundancy.

Costs are exact on the grid and incremental: per-voxel coverage counts say which voxels
only one primitive covers (what dropping it loses) and, on the joint box of a pair and its
merged primitive, what replacing the pair changes. Merges are tried only for primitives
that touch or lie within ``reach`` voxels of each other. Every such pair first gets a
start without fitting (its second moments as an ellipsoid or a box, whichever costs
less); each step fits at most ``max_fits`` new pairs, those whose start beats dropping
their cheaper member by the most, and every candidate and cost is kept until the
coverage changes on its boxes.

A merge fits one superquadric to the interior voxels the pair covers, started from their
second moments (:func:`~lightsq.geometry.fit.moment_init`), against the SDF with the
voxels of the other primitives turned exterior near the pair, as regrow's carving does
(Eq. 7): the merged primitive fills the pair's room instead of growing into its
neighbours.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from .fit import Field, FitConfig, SQState, fit_superquadric, moment_init
from .grid import Grid
from .joint import JointConfig, refine_joint
from .occupancy import each_inside


@dataclass(frozen=True)
class BudgetConfig:
    """``max_primitives``: K (``None``: no count); ``reach`` in voxels; ``max_fits`` new
    merge fits per step; ``max_iou_loss``: what the steps past K may cost in all, in voxel
    IoU (``None``: only steps that raise it); ``merge``: False drops only (no pair is fitted,
    nor its start built: most of the time a step takes); ``drop``: False
    merges only (a drop loses the surface a thin primitive stood for, which the voxel IoU
    barely sees and the Chamfer distance does); ``overlap_cost``: a step also costs
    this times the overlap it adds, as a share of the union (0: the IoU alone, which never
    sees a merged start that grows into its neighbours)."""

    max_primitives: int | None
    fit: FitConfig = field(default_factory=FitConfig)
    reach: float = 2.0
    max_fits: int = 4
    max_iou_loss: float | None = None
    merge: bool = True
    drop: bool = True
    overlap_cost: float = 0.0


class _Box:
    """A primitive's inside mask on its index box ``[lo, hi)``."""

    def __init__(self, params, grid: Grid):
        found = list(each_inside([params], grid))
        if found:
            sl, mask = found[0]
            self.lo = np.array([s.start for s in sl])
            self.mask = mask
        else:  # off the grid: covers nothing
            self.lo = np.zeros(3, int)
            self.mask = np.zeros((0, 0, 0), bool)
        self.hi = self.lo + np.array(self.mask.shape)
        self.volume = int(np.count_nonzero(self.mask))
        self.grown = None  # the mask dilated by the merge reach, once asked for (_near)

    def sl(self, lo=None):
        """Slices of this box, relative to ``lo`` when given."""
        base = self.lo if lo is None else self.lo - lo
        return tuple(slice(int(a), int(a + n)) for a, n in zip(base, self.mask.shape))


class _Coverage:
    """Coverage counts of the current primitives and the IoU's integer terms.

    A step's delta is ``(d_inter, d_union, d_mass)``: the changes of the covered interior,
    of the union and of the primitives' summed voxels (``mass - union`` is the overlap,
    the overlap rate's excess). Its cost is the IoU it loses plus ``overlap_cost`` times
    the overlap it adds, as a share of the union.
    """

    def __init__(self, interior: np.ndarray, boxes: dict, overlap_cost: float = 0.0):
        self.interior = interior
        self.overlap_cost = overlap_cost
        self.counts = np.zeros(interior.shape, np.int32)
        for b in boxes.values():
            self.counts[b.sl()] += b.mask
        self.n_interior = int(np.count_nonzero(interior))
        covered = self.counts > 0
        self.inter = int(np.count_nonzero(covered & interior))
        self.union = int(np.count_nonzero(covered))

    def iou(self, d_inter: int = 0, d_union: int = 0) -> float:
        inter = self.inter + d_inter
        total = self.n_interior + self.union + d_union - inter
        return inter / total if total else 1.0

    def cost(self, delta) -> float:
        d_inter, d_union, d_mass = delta
        return (self.iou() - self.iou(d_inter, d_union)
                + self.overlap_cost * (d_mass - d_union) / max(self.union, 1))

    def drop_delta(self, b: _Box):
        """The delta of removing ``b``: it loses the voxels only it covers."""
        only = (self.counts[b.sl()] == 1) & b.mask
        return (-int(np.count_nonzero(only & self.interior[b.sl()])), -int(np.count_nonzero(only)),
                -b.volume)

    def replace_delta(self, old, new):
        """The delta of replacing the boxes ``old`` by ``new``, on their joint box."""
        boxes = [*old, *new]
        lo = np.min([b.lo for b in boxes], axis=0)
        hi = np.max([b.hi for b in boxes], axis=0)
        region = tuple(slice(int(a), int(b)) for a, b in zip(lo, hi))
        before = self.counts[region]
        after = before.copy()
        for b in old:
            after[b.sl(lo)] -= b.mask
        for b in new:
            after[b.sl(lo)] += b.mask
        inside = self.interior[region]
        was, now = before > 0, after > 0
        return (int(np.count_nonzero(now & inside)) - int(np.count_nonzero(was & inside)),
                int(np.count_nonzero(now)) - int(np.count_nonzero(was)),
                sum(b.volume for b in new) - sum(b.volume for b in old))

    def apply(self, old, new, delta):
        for b in old:
            self.counts[b.sl()] -= b.mask
        for b in new:
            self.counts[b.sl()] += b.mask
        self.inter += delta[0]
        self.union += delta[1]


def _ball(radius: float) -> np.ndarray:
    r = int(np.ceil(radius))
    g = np.arange(-r, r + 1)
    return (g[:, None, None] ** 2 + g[None, :, None] ** 2 + g[None, None, :] ** 2) <= radius ** 2


def _near(a: _Box, b: _Box, reach: float, ball: np.ndarray) -> bool:
    """Whether ``b`` covers a voxel within ``reach`` voxels of ``a``'s."""
    r = ball.shape[0] // 2
    lo, hi = np.maximum(a.lo - r, b.lo), np.minimum(a.hi + r, b.hi)
    if np.any(hi <= lo) or not a.mask.any() or not b.mask.any():
        return False
    if a.grown is None:  # a's mask dilated by the ball, on its box a.lo - r
        a.grown = ndimage.binary_dilation(np.pad(a.mask, r), structure=ball)
    ga = a.grown[tuple(slice(int(l - (a.lo[d] - r)), int(h - (a.lo[d] - r)))
                       for d, (l, h) in enumerate(zip(lo, hi)))]
    gb = b.mask[tuple(slice(int(l - b.lo[d]), int(h - b.lo[d])) for d, (l, h) in enumerate(zip(lo, hi)))]
    return bool(np.any(ga & gb))


def _moment_start(a: _Box, b: _Box, cov: _Coverage, sdf: np.ndarray, grid: Grid):
    """The second-moment superquadric of the interior voxels the pair covers."""
    lo, hi = np.minimum(a.lo, b.lo), np.maximum(a.hi, b.hi)
    region = tuple(slice(int(l), int(h)) for l, h in zip(lo, hi))
    pair = np.zeros(tuple(hi - lo), bool)
    pair[a.sl(lo)] |= a.mask
    pair[b.sl(lo)] |= b.mask
    voxels = pair & cov.interior[region]
    if not voxels.any():
        voxels = pair
    pts = grid.centers(tuple(lo), tuple(hi))[voxels.reshape(-1)]
    depth = sdf[region][voxels]
    k = int(np.argmin(depth))
    return moment_init(pts, pts[k], max(float(-depth[k]), grid.voxel), grid.voxel, reach=np.inf)


def _best_start(a: _Box, b: _Box, cov: _Coverage, sdf: np.ndarray, grid: Grid):
    """The pair's moment start as an ellipsoid or as a box, whichever loses less IoU:
    ``(state, box)``. The moment scales are a uniform box's, so the box start is the
    consistent one for box-like pairs (two halves of a slab)."""
    best, start = None, _moment_start(a, b, cov, sdf, grid)
    for eps in ((1.0, 1.0), (0.2, 0.2)):
        state = start.copy()
        state.eps = np.array(eps)
        box = _Box(state.params(), grid)
        d = cov.replace_delta((a, b), (box,))
        if best is None or cov.cost(d) < best[0]:
            best = (cov.cost(d), state, box)
    return best[1], best[2]


def _merge_fit(a: _Box, b: _Box, init, cov: _Coverage, sdf: np.ndarray, work: np.ndarray,
               grid: Grid, cfg: BudgetConfig):
    """Fit the pair's superquadric from ``init`` against ``sdf`` with the other primitives'
    voxels near the pair turned exterior (``work``: a scratch copy of ``sdf``)."""
    pad = int(np.ceil(cfg.fit.band * cfg.fit.tau_start)) + 2
    lo = np.maximum(np.minimum(a.lo, b.lo) - pad, 0)
    hi = np.minimum(np.maximum(a.hi, b.hi) + pad, grid.resolution)
    region = tuple(slice(int(l), int(h)) for l, h in zip(lo, hi))
    others = cov.counts[region].copy()
    others[a.sl(lo)] -= a.mask
    others[b.sl(lo)] -= b.mask
    work[region] = np.where(others > 0, np.maximum(sdf[region], grid.voxel), sdf[region])
    try:
        return fit_superquadric(Field(work, grid), init, cfg.fit)
    finally:
        work[region] = sdf[region]


def _touches(box: _Box, lo, hi) -> bool:
    return bool(np.all(box.lo < hi) and np.all(lo < box.hi))


def refine_kept(kept, sdf: np.ndarray, grid: Grid, cfg: JointConfig):
    """:func:`reduce_to_budget`'s ``kept`` refined together (:func:`refine_joint`), or None
    where that lowers the voxel IoU the budget ranks by: the refinement lowers its own cost
    (the truncated SDF and the overlap), not the IoU."""
    states = refine_joint([SQState(np.array(e, float), np.log(a), np.array(R, float),
                                   np.array(t, float)) for (e, a, R, t), _ in kept],
                          np.asarray(sdf), grid, cfg)
    refined = [(state.params(), sources) for state, (_, sources) in zip(states, kept)]
    interior = np.asarray(sdf) < 0

    def iou(prims):
        return _Coverage(interior, {i: _Box(p, grid) for i, (p, _) in enumerate(prims)}).iou()

    return refined if iou(refined) >= iou(kept) else None


def reduce_to_budget(params, sdf: np.ndarray, grid: Grid, cfg: BudgetConfig):
    """Reduce superquadrics to at most ``cfg.max_primitives`` (see the module docstring).

    Parameters
    ----------
    params : sequence of (shape, scale, rotation, translation)
        In the normalized frame.
    sdf : (r, r, r) float
        The shape's full SDF on ``grid``, negative inside.
    grid : Grid
    cfg : BudgetConfig

    Returns
    -------
    kept : list of (params, sources)
        The remaining primitives in order of their first source; ``sources`` is the
        sorted tuple of input indices each stands for (one, or more after merges).
    """
    sdf = np.asarray(sdf, dtype=np.float32)
    current = {i: (tuple(p), (i,)) for i, p in enumerate(params)}
    boxes = {i: _Box(p, grid) for i, p in enumerate(params)}
    cov = _Coverage(sdf < 0, boxes, cfg.overlap_cost)
    ball = _ball(cfg.reach)
    work = sdf.copy()
    next_id = len(current)
    target = len(current) if cfg.max_primitives is None else cfg.max_primitives
    spent = 0.0  # the costs of the steps taken past K
    neighbours = {i: {j for j in boxes if j != i and cfg.merge
                      and _near(boxes[i], boxes[j], cfg.reach, ball)} for i in boxes}
    # Candidate replacements of a pair (i, j): its moment start, then also its fit; each
    # (params, box); their deltas, like the drops', are kept until the coverage changes
    # on their box.
    merges: dict = {}
    fitted: set = set()
    deltas: dict = {}
    while current:
        for i in current:
            if ("drop", i) not in deltas:
                deltas[("drop", i)] = cov.drop_delta(boxes[i])
        for i in current:
            for j in neighbours[i]:
                if i < j and (i, j) not in merges:
                    merges[(i, j)] = [_best_start(boxes[i], boxes[j], cov, sdf, grid)]
        for key, cands in merges.items():
            for c, (_, box) in enumerate(cands):
                if ("merge", key, c) not in deltas:
                    deltas[("merge", key, c)] = cov.replace_delta(
                        (boxes[key[0]], boxes[key[1]]), (box,))
        cost = {k: cov.cost(d) for k, d in deltas.items()}
        # Fit first the pairs whose start already beats dropping their cheaper member most.
        unfitted = sorted((cost[("merge", k, 0)] - min(cost[("drop", k[0])], cost[("drop", k[1])]), k)
                          for k in merges if k not in fitted)
        for _, (i, j) in unfitted[:cfg.max_fits]:
            state = _merge_fit(boxes[i], boxes[j], merges[(i, j)][0][0], cov, sdf, work, grid, cfg)
            box = _Box(state.params(), grid)
            merges[(i, j)].append((state, box))
            deltas[("merge", (i, j), 1)] = d = cov.replace_delta((boxes[i], boxes[j]), (box,))
            cost[("merge", (i, j), 1)] = cov.cost(d)
            fitted.add((i, j))
        options = [(cost[("drop", i)], 0, (i,), -1) for i in current] if cfg.drop else []
        options += [(cost[("merge", k, c)], 1, k, c) for k, cands in merges.items()
                    for c in range(len(cands))]
        if not options:
            break
        best, kind, gone, c = min(options)
        delta = deltas[("drop", gone[0]) if not kind else ("merge", gone, c)]
        if len(current) <= target:
            if best >= 0 if cfg.max_iou_loss is None else spent + best > cfg.max_iou_loss:
                break
            spent += best
        old = [boxes[g] for g in gone]
        new = [merges[gone][c][1]] if kind else []
        cov.apply(old, new, delta)
        changed_lo = np.min([b.lo for b in old + new], axis=0)
        changed_hi = np.max([b.hi for b in old + new], axis=0)
        if kind:
            state, box = merges[gone][c]
            sources = tuple(sorted(s for g in gone for s in current[g][1]))
            current[next_id], boxes[next_id] = (state.params(), sources), box
        for g in gone:
            del current[g], boxes[g]
            for n in neighbours.pop(g):
                neighbours[n].discard(g)
        merges = {k: v for k, v in merges.items() if not set(k) & set(gone)}
        fitted = {k for k in fitted if k in merges}
        deltas = {k: d for k, d in deltas.items() if _still_valid(k, d, merges, current, boxes,
                                                                  changed_lo, changed_hi)}
        if kind:
            neighbours[next_id] = {j for j in current if j != next_id
                                   and _near(boxes[next_id], boxes[j], cfg.reach, ball)}
            for j in neighbours[next_id]:
                neighbours[j].add(next_id)
            next_id += 1
    return sorted(current.values(), key=lambda v: v[1][0])


def _still_valid(key, delta, merges, current, boxes, lo, hi) -> bool:
    """Whether a cached delta survives a step that changed the coverage on ``[lo, hi)``."""
    if key[0] == "drop":
        return key[1] in current and not _touches(boxes[key[1]], lo, hi)
    _, pair, c = key
    if pair not in merges:
        return False
    involved = [boxes[pair[0]], boxes[pair[1]], merges[pair][c][1]]
    return not any(_touches(b, lo, hi) for b in involved)
