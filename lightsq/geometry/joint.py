"""Joint refinement: every primitive moved at once against the shape's SDF, with a penalty
on overlap.

The block-regrow-fill sequence fits each primitive to an SDF carved by the ones before
it (Eq. 6), so a primitive stops short of its neighbours (the carving's clearance) and
never returns to regions it gave up. This pass refits all of them together. The union of
the primitives has the radial distance ``phi_U(x) = min_i phi_i(x)`` (Eq. 4 per
primitive) and the residuals over the voxels near the surface or inside it are

* **fit**: ``clip(phi_U, -tau, tau) - clip(sdf, -tau, tau)``, the TSDF matching of §3.1
  for the union (unweighted: an uncovered interior voxel and a covered exterior one cost
  the same, as they do in the voxel IoU);
* **overlap**: ``sqrt(lambda) * (phi_(2)(x) - offset)`` where the second-smallest radial
  distance ``phi_(2)`` is negative, i.e. ``x`` is inside two primitives: it pushes the
  shallower one out. With ``offset`` 0 it is the plain quadratic, whose price and pull
  vanish as the overlap gets shallow, so a thin lens of overlap is almost free; a
  positive offset charges each doubly covered voxel at least ``lambda * offset^2``, a
  count of them as the overlap rate counts them;
* **structure** (given the convex split's parts and each structural primitive's part):
  ``sqrt(lambda) * phi_(1)(x)`` where a block or regrow primitive would newly cover a
  voxel of another part, so the refinement fills gaps without moving a part's
  primitive across the split's cuts (a hat grown into the head below it).

Each residual depends on one primitive only (the minimiser, or the second one), so the
Gauss-Newton matrix is block diagonal given who is nearest: every iteration recomputes
the two smallest distances at every voxel, then takes one damped step of all primitives
at once with a common damping, accepted only if the total cost falls. The truncation is
annealed from ``tau_start`` to ``tau_end`` voxels, as in the single fit
(:mod:`lightsq.geometry.fit`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from . import sqkernels
from .fit import SQState, box_of
from .grid import Grid


@dataclass(frozen=True)
class JointConfig:
    """Settings of the joint refinement."""

    iterations: int = 8
    overlap_weight: float = 10.0  # lambda: the overlap penalty's weight
    tau_start: float = 2.0        # truncation, in voxels, annealed down to ...
    tau_end: float = 1.0          # ... this
    band: float = 2.0             # residual voxels: sdf below band * tau_start
    max_move: float = 4.0         # voxels: how far each axis and the centre may move
    #: The same bound for block and regrow primitives; 0 keeps them fixed. A voxel closes
    #: their side of the carving's clearance too (voxel IoU +0.007 on the 53 shared meshes)
    #: but lets a part's primitive creep into its neighbour's part (a snowman's hat).
    structural_max_move: float = 0.0
    min_scale: float = 0.5        # in voxels
    max_scale: float = 2.0        # in units of the normalized cube's half-size
    #: voxels: the overlap residual's offset (module docstring); 0 is the plain quadratic.
    overlap_offset: float = 0.0


@njit(cache=True)
def _two_nearest(points, at, voxel, E, LA, Rs, Ts, lo, hi, cutoff):
    """The smallest and second-smallest radial distance at each point, and whose, where
    they are below ``cutoff``; entries at or above it may be any value at or above it
    (``+inf``, owner -1).

    ``points`` are voxel centres, ``at`` the grid's map from voxel to point index (-1: not
    a point). Primitive ``k`` is evaluated only at points inside its grown bounding box
    ``[lo[k], hi[k]]``, found through the map from the box's voxel range; elsewhere its
    distance counts as ``+inf``. Every point sees the primitives in index order, so ties
    go to the lower index. A primitive whose log-free lower bound
    (:func:`~lightsq.geometry.sqkernels.radial_bounds`, exponents up to 2) already
    exceeds the second-smallest distance so far cannot change either, and is skipped
    before the exact, logarithm-heavy distance: most of the pairs, where boxes overlap far
    from the primitives' surfaces. So is one whose lower bound reaches ``cutoff``: the
    refinement reads the nearest distance only below the truncation ``tau`` (the fit
    residual is clipped there) and the second only below 0 (the overlap).
    """
    n, m = points.shape[0], E.shape[0]
    d1 = np.full(n, np.inf)
    d2 = np.full(n, np.inf)
    a1 = np.full(n, -1, np.int64)
    a2 = np.full(n, -1, np.int64)
    first = np.empty((m, 3), np.int64)
    end = np.empty((m, 3), np.int64)
    for k in range(m):
        first[k], end[k] = sqkernels.index_box(lo[k], hi[k], voxel, at.shape[0])
    _nearest_by_slab(points, at, E, LA, Rs, Ts, lo, hi, cutoff, first, end, d1, a1, d2, a2)
    return d1, a1, d2, a2


@njit(cache=True, parallel=True)
def _nearest_by_slab(points, at, E, LA, Rs, Ts, lo, hi, cutoff, first, end, d1, a1, d2, a2):
    """:func:`_two_nearest`'s loop, the grid's ``x`` slabs in parallel: a point lies in one
    slab, where it sees the primitives in index order, so the result is the sequential
    one. The iterations visit the even slabs, then the odd ones: split into contiguous
    runs per thread, each thread gets slabs from all over the shape, whose work varies
    along ``x``."""
    inv_a = np.exp(-LA)
    R = at.shape[0]
    half = (R + 1) // 2
    for j in prange(R):
        gi = 2 * j if j < half else 2 * (j - half) + 1
        for k in range(E.shape[0]):
            if gi < first[k, 0] or gi >= end[k, 0]:
                continue
            c_lo, c_hi, bounded = sqkernels.bound_constants(E[k, 0], E[k, 1])
            for gj in range(first[k, 1], end[k, 1]):
                for gk in range(first[k, 2], end[k, 2]):
                    i = at[gi, gj, gk]
                    if i < 0:
                        continue
                    x, y, z = points[i, 0], points[i, 1], points[i, 2]
                    if (x < lo[k, 0] or x > hi[k, 0] or y < lo[k, 1] or y > hi[k, 1]
                            or z < lo[k, 2] or z > hi[k, 2]):
                        continue
                    if bounded and min(d2[i], cutoff) < np.inf:
                        below, _ = sqkernels.radial_bounds(x, y, z, E[k, 0], E[k, 1],
                                                           inv_a[k], c_lo, c_hi, Rs[k], Ts[k])
                        below -= 1e-7 * (abs(below) + 1.0)
                        if below > d2[i] or below >= cutoff:
                            continue
                    d = sqkernels.point_radial_sdf(x, y, z, E[k, 0], E[k, 1], LA[k], Rs[k],
                                                   Ts[k])
                    if d < d1[i]:
                        d2[i], a2[i] = d1[i], a1[i]
                        d1[i], a1[i] = d, k
                    elif d < d2[i]:
                        d2[i], a2[i] = d, k


class _Union:
    """The primitives' parameters as arrays, for the compiled nearest-two query."""

    def __init__(self, states: list[SQState], pad: float):
        self.states = states
        self.E = np.array([s.eps for s in states], dtype=np.float64)
        self.LA = np.array([s.log_a for s in states], dtype=np.float64)
        self.Rs = np.array([s.R for s in states], dtype=np.float64)
        self.Ts = np.array([s.t for s in states], dtype=np.float64)
        boxes = [box_of(s, pad) for s in states]
        self.lo = np.array([b[0] for b in boxes], dtype=np.float64)
        self.hi = np.array([b[1] for b in boxes], dtype=np.float64)

    def nearest(self, voxels: "_Voxels", cutoff: float = math.inf):
        """``(d1, a1, d2, a2)`` of :func:`_two_nearest`, exact below ``cutoff``."""
        return _two_nearest(voxels.points, voxels.at, voxels.voxel, self.E, self.LA, self.Rs,
                            self.Ts, self.lo, self.hi, float(cutoff))


class _Voxels:
    """The residual voxels: centres ``points (n, 3)`` and the grid's map ``at`` from voxel
    to point index (-1 elsewhere)."""

    def __init__(self, idx: np.ndarray, grid: Grid):
        self.points = grid.point_of(idx)
        self.at = np.full(grid.shape, -1, np.int64)
        self.at[tuple(idx.T)] = np.arange(len(idx))
        self.voxel = grid.voxel


class _Foreign:
    """Where each structural primitive must not newly cover: the voxels of another part
    than its own (the one most of its voxels are in at the start) that it did not cover
    at the start."""

    def __init__(self, label: np.ndarray, start: np.ndarray, home: np.ndarray):
        self.label, self.start, self.home = label, start, home  # home[k]: -1 for none

    @classmethod
    def build(cls, parts, structural, idx, d1, a1):
        """The rule for the residual voxels ``idx``, or None without parts."""
        if parts is None or structural is None or not any(structural):
            return None
        label = np.asarray(parts)[tuple(idx.T)]
        start = np.where(d1 < 0.0, a1, -1)
        home = np.full(len(structural), -1, np.int64)
        for k, is_structural in enumerate(structural):
            mine = label[(start == k) & (label >= 0)]
            if is_structural and len(mine):
                home[k] = int(np.bincount(mine).argmax())
        return cls(label, start, home)

    def _foreign(self, home, k):
        """The rule for primitive(s) ``k`` of part(s) ``home`` (scalars or per voxel)."""
        return (self.label >= 0) & (self.label != home) & (self.start != k)

    def of(self, k: int):
        """``(n,)`` bool: the voxels foreign to primitive ``k``, or None (no part)."""
        return None if self.home[k] < 0 else self._foreign(self.home[k], k)

    def trespass(self, d1, a1):
        """``(n,)`` bool: voxels whose nearest primitive covers them although foreign."""
        home = self.home[np.maximum(a1, 0)]
        return (d1 < 0.0) & (a1 >= 0) & (home >= 0) & self._foreign(home, a1)


def _cost(d1, a1, d2, target, tau, lam, offset, foreign=None):
    fit = np.clip(np.minimum(d1, 1e9), -tau, tau) - target
    over = np.where(d2 < 0.0, d2 - offset, 0.0)
    cost = float(np.sum(fit * fit) + lam * np.sum(over * over))
    if foreign is not None:
        cross = np.where(foreign.trespass(d1, a1), d1, 0.0)
        cost += lam * float(np.sum(cross * cross))
    return cost


def refine_joint(states: list[SQState], sdf: np.ndarray, grid: Grid, cfg: JointConfig,
                 parts: np.ndarray | None = None,
                 structural: list[bool] | None = None) -> list[SQState]:
    """Refine all primitives together (module docstring).

    Parameters
    ----------
    states : list of SQState
        The primitives, in the normalized frame.
    sdf : (r, r, r) float
        The shape's full SDF on ``grid`` (uncarved).
    grid : Grid
    cfg : JointConfig
    parts : (r, r, r) int, optional
        Part label per voxel (-1 outside); with ``structural``, the structure residual.
    structural : list of bool, optional
        Which primitives belong to one part (block, regrow): their part is the one most
        of their voxels are in at the start; they move at most ``cfg.structural_max_move``
        voxels (0: fixed; they still count in the union and the overlaps).

    Returns
    -------
    list of SQState, in the same order (a primitive no residual touches is unchanged).
    """
    if not states or cfg.iterations <= 0:
        return list(states)
    V = grid.voxel
    lo_log, hi_log = math.log(cfg.min_scale * V), math.log(cfg.max_scale)
    sdf = np.asarray(sdf, dtype=np.float64)
    reach = cfg.band * cfg.tau_start * V
    idx = np.argwhere(sdf < reach)          # the interior and an outer band
    voxels = _Voxels(idx, grid)
    points = voxels.points
    values = sdf[tuple(idx.T)]
    states = [s.copy() for s in states]
    # Only the band and the interior are residuals, so a primitive growing through the far
    # exterior would pay nothing; each stays near its start (the clearance it closes is a
    # few voxels). Unbounded, a sliver along a thin wall of a CAD part stretched across the
    # whole grid (Chamfer distance 0.040 -> 0.140 at an unchanged IoU).
    is_structural = [bool(structural and structural[k]) for k in range(len(states))]
    moves = [V * (cfg.structural_max_move if st else cfg.max_move) for st in is_structural]
    bounds = [(np.minimum(np.log(np.exp(s.log_a) + move), hi_log), s.t - move, s.t + move)
              for s, move in zip(states, moves)]
    # The current states' distances, exact below the truncation they were taken at. The
    # truncation only shrinks, so they serve every later iteration until a step is
    # accepted (a larger pad only adds values above it), and the structure rule, which
    # reads them below 0.
    tau = V * cfg.tau_start
    near = _Union(states, cfg.band * tau + V).nearest(voxels, tau)
    foreign = _Foreign.build(parts, structural, idx, near[0], near[1])
    frozen = [move <= 0.0 for move in moves]
    n = cfg.iterations
    lam = float(cfg.overlap_weight)
    offset = V * cfg.overlap_offset
    mu = 1e-2
    for it in range(n):
        frac = min(1.0, it / max(1.0, (2.0 / 3.0) * (n - 1)))
        tau = V * cfg.tau_start * (cfg.tau_end / cfg.tau_start) ** frac
        target = np.clip(values, -tau, tau)
        d1, a1, d2, a2 = near
        cost0 = _cost(d1, a1, d2, target, tau, lam, offset, foreign)
        own, second = _groups(a1, len(states)), _groups(a2, len(states))
        steps = [None if frozen[k] else
                 _step_system(states[k], points, d1, d2, own[k], second[k], target, tau, lam,
                              offset, None if foreign is None else foreign.of(k))
                 for k in range(len(states))]
        for _ in range(4):
            trial = [s if sys is None else _moved(s, _solve(sys, mu), lo_log, bound)
                     for s, sys, bound in zip(states, steps, bounds)]
            t1, b1, t2, b2 = _Union(trial, cfg.band * tau + V).nearest(voxels, tau)
            if _cost(t1, b1, t2, target, tau, lam, offset, foreign) < cost0:
                states, mu, near = trial, max(mu / 3.0, 1e-6), (t1, b1, t2, b2)
                break
            mu *= 4.0
    return states


def _moved(state: SQState, step: np.ndarray, lo_log: float, bound) -> SQState:
    """``state`` stepped within ``bound``: its log-scale ceiling and its centre's box."""
    hi_log, t_lo, t_hi = bound
    out = state.stepped(step, lo_log, hi_log)
    out.t = np.clip(out.t, t_lo, t_hi)
    return out


def _groups(owner: np.ndarray, m: int) -> list[np.ndarray]:
    """The points of each primitive ``0..m-1`` by ``owner`` (-1: none), in ascending order."""
    # A stable sort of 16-bit keys is a radix sort (the common case: under 32767 primitives).
    keys = owner.astype(np.int16) if m < np.iinfo(np.int16).max else owner
    order = np.argsort(keys, kind="stable")
    ends = np.cumsum(np.bincount(owner + 1, minlength=m + 1))
    return np.split(order, ends[:-1])[1:]


def _step_system(state, points, d1, d2, own, second, target, tau, lam, offset, mine=None):
    """Gauss-Newton system ``(H, g)`` of one primitive's residuals, or None.

    ``own``: the points it is nearest at, ``second``: those it is second nearest at (both
    ascending); ``mine``: where it must not newly cover (:meth:`_Foreign.of`), or None;
    ``offset``: the overlap residual's, in the grid's units.
    """
    fit = own[np.abs(d1[own]) < tau]
    over = second[d2[second] < 0.0]
    phi2 = d2[over]
    res2 = phi2 - offset
    if mine is not None:
        cross = own[(d1[own] < 0.0) & mine[own]]
        if len(cross):
            over, phi2 = np.concatenate([over, cross]), np.concatenate([phi2, d1[cross]])
            res2 = np.concatenate([res2, d1[cross]])
            order = np.argsort(over, kind="stable")
            over, phi2, res2 = over[order], phi2[order], res2[order]
    if len(fit) + len(over) < 11:
        return None
    args = state.kernel_args()
    res = np.clip(d1[fit], -tau, tau) - target[fit]
    H, g, _ = sqkernels.normal_equations(points[fit], *args, d1[fit], res,
                                         np.ones(len(res)), tau)
    if len(over):
        H2, g2, _ = sqkernels.normal_equations(points[over], *args, phi2, res2,
                                               np.full(len(phi2), lam), np.inf)
        H, g = H + H2, g + g2
    return H, g


def _solve(system, mu):
    H, g = system
    diag = np.diag(H).copy()
    diag[diag <= 0] = 1e-12
    try:
        return -np.linalg.solve(H + mu * np.diag(diag), g)
    except np.linalg.LinAlgError:
        return np.zeros(11)
