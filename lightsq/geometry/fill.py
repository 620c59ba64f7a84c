"""Carving fill (§3.2, §3.3.2 step 3): fit superquadrics component by component.

The interior of the (carved) SDF is split into 26-connected components; the largest is
visited first, initialised at its maximal inscribed sphere (the deepest voxel of the
component in the full, carved SDF; its depth is the radius), fitted, tested, and, when
accepted, carved out of the SDF (Eq. 6) so later primitives cannot enter it. Components
are relabelled after every attempt (only those its carving or skipped ball touched).

For every attempt the loop records the raw "SDF update history" that residual pruning
(§3.4) classifies: the inscribed sphere and its updated voxels, grouped by the set of
primitives that had carved each of them. It also records why each interior voxel it left
unfilled was left (:data:`REASONS`): the acceptance test that rejected the fit of its ball,
in-loop pruning, or, for the components still there when the loop ended, the size or
radius rule or the limit that stopped the loop.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..progress import report
from . import superquadric as sq
from .carve import carve_box, carve_into
from .fit import Field, FitConfig, SQState, box_of, fit_superquadric, moment_init
from .grid import Grid
from .labelkernels import interior_components, relabel_box
from .prune import MAIN, PruneConfig, classify, keep, sphere_updates


#: Why the fill left a voxel unfilled; code ``k`` of :attr:`FillResult.unfilled` is
#: ``REASONS[k]`` ("": not left by a rejection). A rejected fit fails ``new_voxels``
#: (covers too few still-interior voxels), ``precision`` (too little of what it covers was
#: still interior) or ``volume`` (a sheet thinner than a voxel); ``pruned``: skipped by
#: in-loop pruning; ``size`` / ``radius``: a component below ``min_component_voxels`` /
#: ``min_radius``; ``max_primitives`` / ``max_attempts`` / ``max_failures``: a fillable
#: component left when that limit stopped the loop.
REASONS = ("", "new_voxels", "precision", "volume", "pruned", "size", "radius",
           "max_primitives", "max_attempts", "max_failures")


@dataclass(frozen=True)
class FillConfig:
    """Parameters of the fill loop (lengths in voxels unless noted)."""

    fit: FitConfig = field(default_factory=FitConfig)
    max_primitives: int = 200
    min_component_voxels: int = 30  # smaller components are left unfilled
    min_radius: float = 1.0  # components whose inscribed radius is below are left unfilled
    min_new_voxels: int = 20  # an accepted primitive covers at least this many new voxels
    #: ... and at least this share of the shape's interior voxels (the larger of the two
    #: binds). A primitive's gain in voxel IoU is about its new voxels over the interior,
    #: so a share spends primitives alike on every shape; a count alone asks as many voxels
    #: of a thin shape's primitive (a small interior, each voxel a larger share) as of a
    #: bulky one's. 0: the count alone.
    min_new_share: float = 0.0
    min_precision: float = 0.7  # share of its covered voxels that were still interior
    min_volume_ratio: float = 0.5  # covered voxel volume / analytic volume
    max_attempts: int = 400
    #: Stop after this many rejected fits in a row (``None``: never). A rejected fit skips
    #: only its inscribed ball, so a long sliver the fit cannot follow is revisited ball
    #: by ball; a finer grid (multiscale) resolves many such slivers along a rough surface.
    max_failures: int | None = None
    #: Moments for the initial guess come from the component's voxels this close to its
    #: deepest point (normalized units); ``None``: ``2 r + 2 V`` (a local patch of a big
    #: component); ``inf``: the whole component (regions already near-convex).
    init_reach: float | None = None
    #: Skip components inside the loop by their pruning category (the paper's exact
    #: mode, §3.4); ``None`` fills everything and leaves pruning to a later stage.
    prune: PruneConfig | None = None


@dataclass
class Attempt:
    """One visited component: its inscribed sphere and what happened to it."""

    center: np.ndarray  # (3,) deepest voxel centre
    radius: float  # inscribed-sphere radius (full-SDF depth)
    component_voxels: int
    accepted: bool
    primitive: int  # id given to the fitted primitive (start_index + k), or -1
    sphere_voxels: int  # voxels the inscribed sphere covers
    sphere_groups: tuple  # ((frozenset of earlier primitive ids, voxels), ...) it updated
    pruned: bool = False  # skipped by in-loop pruning (never fitted)
    category: str = ""  # in-loop pruning's category, when it ran
    reason: str = ""  # why it was rejected (one of REASONS; "" when accepted)


@dataclass
class FillResult:
    primitives: list  # list of (shape, scale, R, t)
    carved: np.ndarray  # the final carved full SDF
    owner: np.ndarray  # (r,r,r) int32, index of the primitive that last carved a voxel, -1
    attempts: list
    unfilled: np.ndarray  # (r,r,r) uint8, index into REASONS of why a voxel was left


def _rejection(field: Field, state: SQState, cfg: FillConfig, min_new: float) -> str:
    """Why a fit is not kept ("" when it is): it must cover at least ``min_new``
    still-interior voxels, mostly interior ones, and its voxels must account for at least
    ``min_volume_ratio`` of its analytic volume: a sheet thinner than a voxel slips between
    voxel centres, so the cost never sees it."""
    lo, hi = box_of(state, field.grid.voxel)
    pts, vals, _ = field.box(lo, hi)
    if len(pts) == 0:
        return "new_voxels"
    cov = sq.inside(pts, *state.params())
    n_cov = int(np.count_nonzero(cov))
    n_new = int(np.count_nonzero(cov & (vals < 0)))
    s, a, _, _ = state.params()
    if n_new < min_new:
        return "new_voxels"
    if n_new < cfg.min_precision * max(n_cov, 1):
        return "precision"
    if n_cov * field.grid.voxel ** 3 < cfg.min_volume_ratio * sq.volume(s, a):
        return "volume"
    return ""


class UpdateLog:
    """Who updated each voxel: every primitive whose carving changed it, not just the last.

    Each voxel holds the id of its set of updaters; carving a primitive moves its changed
    voxels to the sets extended by it, so a sphere's groups are one count of set ids. The
    earlier stages hand over only their last carver per voxel (``prior``).
    """

    def __init__(self, prior: np.ndarray):
        ids, inverse = np.unique(prior, return_inverse=True)
        self.sets = [frozenset() if i < 0 else frozenset({int(i)}) for i in ids]
        self.set_of = inverse.reshape(prior.shape).astype(np.int32)

    def add(self, owner: np.ndarray, grid: Grid, params, index: int):
        """Record the voxels the carving of primitive ``index`` just marked in ``owner``."""
        lo, hi = carve_box(grid, params)
        sl = tuple(slice(a, b) for a, b in zip(lo, hi))
        changed = owner[sl] == index
        block = self.set_of[sl]  # a view: written in place
        old, inverse = np.unique(block[changed], return_inverse=True)
        first = len(self.sets)
        self.sets.extend(self.sets[k] | {index} for k in old)
        block[changed] = first + inverse.reshape(-1)

    def sphere(self, grid: Grid, center, radius):
        """Voxels of a sphere and its updated ones grouped by their set of updaters."""
        lo, hi = grid.index_box(center - radius, center + radius)
        inside = np.sum((grid.centers(lo, hi) - center) ** 2, axis=1) <= radius * radius
        sl = tuple(slice(a, b) for a, b in zip(lo, hi))
        ids, counts = np.unique(self.set_of[sl].reshape(-1)[inside], return_counts=True)
        groups = tuple((self.sets[k], int(n)) for k, n in zip(ids, counts) if self.sets[k])
        return int(np.count_nonzero(inside)), groups


class _Interior:
    """The 26-connected components of the fill's ``(carved < 0) & ~skip``, kept up to
    date by labelling again only the components a change touched: carving and skipping
    only shrink the interior, so a component can split but never join another. The
    choice is the one a labelling of the whole grid gives (largest, then deepest, then
    first in raster order), at a fraction of its cost over a few hundred attempts.
    """

    def __init__(self, carved: np.ndarray, skip: np.ndarray):
        self.carved, self.skip = carved, skip
        self.labels = np.ones(carved.shape, np.int32)  # one component "1": all, relabelled
        self.size = np.zeros(2, np.int64)
        self.depth = np.zeros(2)
        self.first = np.zeros(2, np.int64)
        self.box = np.array([[0, 0, 0, 0, 0, 0], [0, 0, 0, *carved.shape]], np.int64)
        self.alive = np.array([False, True])
        self._relabel(np.array([1]))

    def _relabel(self, ids: np.ndarray):
        lo, hi = self.box[ids, :3].min(axis=0), self.box[ids, 3:].max(axis=0)
        dead = np.zeros(len(self.alive), np.bool_)
        dead[ids] = True
        self.alive[ids] = False
        n, size, depth, first, box = relabel_box(self.labels, self.carved, self.skip, dead,
                                                 lo, hi, len(self.alive))
        self.size = np.concatenate([self.size, size[1:]])
        self.depth = np.concatenate([self.depth, depth[1:]])
        self.first = np.concatenate([self.first, first[1:]])
        self.box = np.concatenate([self.box, box[1:]])
        self.alive = np.concatenate([self.alive, np.ones(n, bool)])

    def changed(self, lo, hi):
        """Voxels in the index box ``[lo, hi)`` were carved or skipped."""
        sl = tuple(slice(int(a), int(b)) for a, b in zip(lo, hi))
        ids = np.unique(self.labels[sl])  # every label on the grid is a live component's
        ids = ids[ids > 0]
        if len(ids):
            self._relabel(ids)

    def next(self, cfg: FillConfig, V):
        """The largest fillable component: voxel indices, deepest centre and its depth."""
        ok = self.alive & (self.size >= cfg.min_component_voxels) & (self.depth >= cfg.min_radius * V)
        cand = np.flatnonzero(ok)
        if not len(cand):
            return None
        best = cand[np.lexsort((self.first[cand], -self.depth[cand], -self.size[cand]))[0]]
        box = tuple(slice(int(a), int(b)) for a, b in zip(self.box[best, :3], self.box[best, 3:]))
        local = np.nonzero(self.labels[box] == best)
        vals = self.carved[box][local]
        k = int(np.argmin(vals))
        idx = tuple(i + b.start for i, b in zip(local, box))
        center = -1.0 + V * (np.array([i[k] for i in idx], dtype=np.float64) + 0.5)
        return idx, center, float(-vals[k])


def carving_fill(sdf: np.ndarray, grid: Grid, cfg: FillConfig, owner: np.ndarray | None = None,
                 start_index: int = 0) -> FillResult:
    """Fill the interior of ``sdf`` with superquadrics, carving after each one.

    Parameters
    ----------
    sdf : (r, r, r) float
        Full (unclamped) SDF, negative inside; not modified.
    grid : Grid
    cfg : FillConfig
    owner : (r, r, r) int32, optional
        Who carved each voxel so far (-1: nobody), when earlier stages carved already.
    start_index : int
        Index given to the first primitive of this fill (after earlier stages' ones).
    """
    carved = np.array(sdf, dtype=np.float32, copy=True)
    owner = np.full(grid.shape, -1, np.int32) if owner is None else np.array(owner, np.int32)
    updates = UpdateLog(owner)  # reads the earlier stages' carvers before the loop writes
    skip = np.zeros(grid.shape, dtype=bool)
    unfilled = np.zeros(grid.shape, dtype=np.uint8)
    field = Field(carved, grid)
    V = grid.voxel
    # The shape's interior: what is still interior, and what an earlier stage carved (its
    # owner marks every interior voxel its carving changed).
    shape_voxels = int(np.count_nonzero((carved < 0) | (owner >= 0)))
    min_new = max(cfg.min_new_voxels, cfg.min_new_share * shape_voxels)
    interior = _Interior(carved, skip)
    prims, attempts = [], []
    main = set(range(start_index))  # earlier stages' primitives are main (§3.4)
    failures = 0
    while len(prims) < cfg.max_primitives and len(attempts) < cfg.max_attempts:
        if cfg.max_failures is not None and failures >= cfg.max_failures:
            break
        report("primitives", len(prims), cfg.max_primitives)
        comp = interior.next(cfg, V)
        if comp is None:
            break
        idx, center, radius = comp
        voxels, groups = updates.sphere(grid, center, radius)
        pts = grid.point_of(np.stack(idx, axis=1))
        index = start_index + len(prims)
        ok, pruned, category, reason = False, False, "", ""
        if cfg.prune is not None:
            untouched, carvers = sphere_updates(groups, voxels)
            category = classify(untouched, carvers, main.__contains__, cfg.prune)
            pruned = not keep(category, radius / V, cfg.prune)
            reason = "pruned" if pruned else ""
        if not pruned:
            init = moment_init(pts, center, radius, V, cfg.init_reach)
            state = fit_superquadric(field, init, cfg.fit)
            reason = _rejection(field, state, cfg, min_new)
            if reason and not _rejection(field, init, cfg, min_new):
                state, reason = init, ""
            ok = not reason
        attempts.append(Attempt(center, radius, len(pts), ok, index if ok else -1,
                                voxels, groups, pruned, category, reason))
        if not pruned:  # a candidate pruning skipped was never fitted: neutral
            failures = 0 if ok else failures + 1
        if ok:
            params = state.params()
            carve_into(carved, grid, params, owner, index)
            interior.changed(*carve_box(grid, params))
            updates.add(owner, grid, params, index)
            prims.append(params)
            if cfg.prune is not None and category == MAIN:
                main.add(index)
        else:
            # Skip the inscribed sphere's voxels so the loop moves on (§3.4: "skipped").
            ball = np.sum((pts - center) ** 2, axis=1) <= (radius + V) ** 2
            where = tuple(i[ball] for i in idx)
            skip[where] = True
            unfilled[where] = REASONS.index(reason)
            if len(where[0]):
                interior.changed([w.min() for w in where], [w.max() + 1 for w in where])
    _mark_leftovers(unfilled, carved, skip, cfg, V, _stop_reason(len(prims), len(attempts),
                                                                  failures, cfg))
    return FillResult(prims, carved, owner, attempts, unfilled)


def _stop_reason(n_prims: int, n_attempts: int, failures: int, cfg: FillConfig) -> str:
    """The limit that ended the loop, should any fillable component be left."""
    if n_prims >= cfg.max_primitives:
        return "max_primitives"
    if n_attempts >= cfg.max_attempts:
        return "max_attempts"
    return "max_failures" if cfg.max_failures is not None and failures >= cfg.max_failures else ""


def _mark_leftovers(unfilled, carved, skip, cfg: FillConfig, V, stop: str):
    """Mark the components left when the loop ended by the rule that keeps them unfilled
    (``size`` before ``radius``), and fillable ones by the limit that stopped the loop."""
    comps = _components(carved, skip)
    if comps is None:
        return
    box, interior, labels, sizes, depth = comps
    code = np.full(len(sizes), REASONS.index(stop), np.uint8)
    code[depth < cfg.min_radius * V] = REASONS.index("radius")
    code[sizes < cfg.min_component_voxels] = REASONS.index("size")
    unfilled[box][interior] = code[labels[interior]]


def _components(carved, skip):
    """The 26-connected components of the unskipped interior, inside its index box
    (:func:`~lightsq.geometry.labelkernels.interior_components`).

    Labelling inside the box numbers the components as labelling the whole grid does (the
    raster order of their first voxels is the same), for a fraction of the voxels.
    Returns ``(box, interior, labels, sizes, depth)`` (the last two per label ``0..n``,
    entry 0 unused; ``depth`` is the deepest ``-carved``), or None without an interior.
    """
    lo, hi, interior, labels, sizes, depth = interior_components(carved, skip)
    if np.any(hi <= lo):
        return None
    box = tuple(slice(int(a), int(b)) for a, b in zip(lo, hi))
    return box, interior, labels, sizes, depth

