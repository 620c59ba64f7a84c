"""Marching-Primitives' single-superquadric fit: EM with an outlier prior, a few
Levenberg-Marquardt steps per EM iteration and the axis / 45-degree "duality" switches.

This is the inner routine of :func:`lightsq.geometry.mps.marching_primitives`; see that
module for the reference it follows and the deviations from it. Everything here is pure
numpy on float64 and uses no randomness.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lightsq.geometry.grid import Grid
from lightsq.geometry.superquadric import (
    EPS_MAX,
    EPS_MIN,
    radial_sdf,
    radial_sdf_jacobian,
    rotation_from_increment,
)

#: Damping of the first LM step of a fit (Marquardt scaling, ``H + lam diag(H)``).
LM_LAMBDA0 = 1e-2
_LAM_MIN, _LAM_MAX = 1e-9, 1e9


@dataclass(frozen=True)
class SQ:
    """One superquadric: shape ``(e1, e2)``, scale ``(ax, ay, az)``, rotation (columns are
    the axes) and translation; local coordinates are ``R.T (x - t)``."""

    shape: np.ndarray
    scale: np.ndarray
    rotation: np.ndarray
    translation: np.ndarray

    def sdf(self, points: np.ndarray) -> np.ndarray:
        return radial_sdf(points, self.shape, self.scale, self.rotation, self.translation)

    def half_extent(self) -> np.ndarray:
        """Half-size of the world axis-aligned box containing the primitive."""
        return np.abs(self.rotation) @ self.scale

    def retract(self, delta: np.ndarray) -> "SQ":
        """Apply a step in the Jacobian's coordinates (e, log a, rotation increment, t)."""
        return SQ(
            self.shape + delta[0:2],
            self.scale * np.exp(np.clip(delta[2:5], -20.0, 20.0)),
            rotation_from_increment(self.rotation, delta[5:8]),
            self.translation + delta[8:11],
        )


@dataclass(frozen=True)
class FitSettings:
    """The reference's per-fit parameters (names as in the reference, snake_case)."""

    truncation: float
    w: float = 0.99
    tolerance: float = 1e-6
    relative_tolerance: float = 1e-4
    switch_tolerance: float = 1e-1
    max_switch: int = 2
    iter_min: int = 2
    max_opti_iter: int = 3
    max_iter: int = 15
    active_multiplier: float = 3.0
    nan_range: float = 0.0
    similarity: tuple[float, float] = (0.8, 1.2)


class Region:
    """The active box of one fit: voxel index box ``[lo, hi]`` (inclusive) of the grid and
    the current TSDF there (NaN marks voxels already fitted)."""

    def __init__(self, grid: Grid, tsdf: np.ndarray, lo, hi):
        self.grid = grid
        self.lo = np.asarray(lo, dtype=int)
        self.hi = np.asarray(hi, dtype=int)
        self.tsdf = tsdf
        self.t_lb = grid.point_of(self.lo)
        self.t_ub = grid.point_of(self.hi)
        self.corners = np.array(
            [[(self.t_lb, self.t_ub)[(c >> d) & 1][d] for d in range(3)] for c in range(8)]
        )

    def gather(self, sq: SQ, margin: float, keep_nan: bool = False):
        """Voxels of the box inside the primitive's world bounding box grown by ``margin``:
        ``(points (n, 3), target (n,), flat grid indices (n,))``. Exact culling for any test
        ``phi < margin``: outside a primitive the radial distance is at least the
        Euclidean one."""
        h = sq.half_extent() + margin
        lo, hi = self.grid.index_box(sq.translation - h, sq.translation + h)
        lo = np.maximum(lo, self.lo)
        hi = np.minimum(hi, self.hi + 1)
        if np.any(hi <= lo):
            empty = np.zeros(0)
            return np.zeros((0, 3)), empty, empty.astype(np.int64)
        sl = tuple(slice(int(a), int(b)) for a, b in zip(lo, hi))
        target = self.tsdf[sl].ravel()
        ii, jj, kk = np.meshgrid(*(np.arange(a, b) for a, b in zip(lo, hi)), indexing="ij")
        flat = np.ravel_multi_index((ii.ravel(), jj.ravel(), kk.ravel()), self.tsdf.shape)
        points = self.grid.centers(tuple(lo), tuple(hi))
        if not keep_nan:
            ok = ~np.isnan(target)
            points, target, flat = points[ok], target[ok], flat[ok]
        return points, target, flat

    def validity(self, sq: SQ, truncation: float) -> np.ndarray:
        """The reference's six checks: the axis end points ``t +- a_k R[:, k]`` stay within the
        box grown by one truncation, ``[x_lo, y_lo, z_lo, x_hi, y_hi, z_hi]``."""
        ends = sq.rotation * sq.scale  # column k = a_k R[:, k]
        pts = np.concatenate([sq.translation + ends.T, sq.translation - ends.T])
        return np.concatenate(
            [pts.min(axis=0) >= self.t_lb - truncation, pts.max(axis=0) <= self.t_ub + truncation]
        )

    def _upper_scale(self, sq: SQ, truncation: float) -> np.ndarray:
        body = (self.corners - sq.translation) @ sq.rotation
        return np.maximum(np.abs(body).mean(axis=0), truncation)

    def project(self, sq: SQ, truncation: float) -> SQ:
        """Clamp to the reference's bounds: shape in ``[EPS_MIN, EPS_MAX]``, each scale in
        ``[truncation, mean_c |R^T (c - t)|_k]`` over the box corners ``c``, translation in
        the box."""
        return SQ(
            np.clip(sq.shape, EPS_MIN, EPS_MAX),
            np.clip(sq.scale, truncation, self._upper_scale(sq, truncation)),
            sq.rotation,
            np.clip(sq.translation, self.t_lb, self.t_ub),
        )

    def at_bounds(self, sq: SQ, truncation: float):
        """Masks over the 11 step coordinates of parameters at their lower / upper bound."""
        rel = 1e-9
        lo, hi = np.zeros(11, dtype=bool), np.zeros(11, dtype=bool)
        lo[0:2] = sq.shape <= EPS_MIN + rel
        hi[0:2] = sq.shape >= EPS_MAX - rel
        lo[2:5] = sq.scale <= truncation * (1 + rel)
        hi[2:5] = sq.scale >= self._upper_scale(sq, truncation) * (1 - rel)
        span = rel * (1.0 + np.abs(self.t_ub - self.t_lb))
        lo[8:11] = sq.translation <= self.t_lb + span
        hi[8:11] = sq.translation >= self.t_ub - span
        return lo, hi


def inlier_weight(target, phi, sigma2: float, w: float, truncation: float) -> np.ndarray:
    """The reference's EM weights: 1 for voxels outside the shape (``target >= 0``); inside,
    the posterior of being an inlier against a uniform outlier of width ``truncation`` and
    prior ``w``: ``p / (p + c)`` with ``p = exp(-d^2 / (2 sigma2))``,
    ``d = clip(phi, +-T) - target``, ``c = w / ((1 - w) (2 pi sigma2)^(-1/2) T)``."""
    weight = np.ones_like(target)
    if sigma2 < 1e-30:
        return weight
    inside = target < 0.0
    c = w / ((1.0 - w) * (2.0 * np.pi * sigma2) ** -0.5 * truncation)
    d = np.clip(phi[inside], -truncation, truncation) - target[inside]
    p = np.exp(-(d * d) / (2.0 * sigma2))
    weight[inside] = p / (c + p)
    return weight


class _Problem:
    """Weighted, truncated residual ``(clip(phi, +-T) - target) sqrt(weight)`` on a fixed
    set of active voxels."""

    def __init__(self, points, target, weight, truncation):
        self.points, self.target, self.truncation = points, target, truncation
        self.sw = np.sqrt(weight)

    def _residual(self, sq: SQ):
        phi = sq.sdf(self.points)
        r = (np.clip(phi, -self.truncation, self.truncation) - self.target) * self.sw
        return phi, r

    def cost(self, sq: SQ) -> float:
        if len(self.target) == 0:
            return 0.0
        _, r = self._residual(sq)
        return float(r @ r)

    def normal(self, sq: SQ):
        """Cost and the Gauss-Newton system; Jacobian rows are nonzero only in the band
        ``|phi| < T``, so only those are evaluated."""
        if len(self.target) == 0:
            return 0.0, np.zeros((11, 11)), np.zeros(11)
        phi, r = self._residual(sq)
        band = np.abs(phi) < self.truncation
        _, jac = radial_sdf_jacobian(
            self.points[band], sq.shape, sq.scale, sq.rotation, sq.translation
        )
        jac *= self.sw[band, None]
        return float(r @ r), jac.T @ jac, jac.T @ r[band]


def _damped_step(H, g, lam, x, at_bounds):
    """Solve ``(H + lam diag(H)) delta = -g`` over the coordinates not held at a bound
    (held: at a bound with the gradient, or the step, pointing outward). ``None`` when no
    coordinate is free to move."""
    n = len(g)
    lo, hi = at_bounds(x) if at_bounds is not None else (np.zeros(n, bool), np.zeros(n, bool))
    held = (lo & (g > 0)) | (hi & (g < 0))
    delta = np.zeros(n)
    for _ in range(n):
        free = ~held
        if not np.any(g[free]):
            return None
        Hf = H[np.ix_(free, free)]
        d = np.diag(Hf)
        d = np.maximum(d, 1e-12 * max(float(d.max()), 1e-300))
        try:
            step = np.linalg.solve(Hf + lam * np.diag(d), -g[free])
        except np.linalg.LinAlgError:
            return np.full(n, np.nan)
        delta[:] = 0.0
        delta[free] = step
        out = (lo & (delta < 0)) | (hi & (delta > 0))
        if not np.any(out):
            break
        held |= out
    return delta


def lm_steps(normal, cost, retract, x, n_evals: int, lam: float, at_bounds=None):
    """Levenberg-Marquardt with Marquardt scaling, limited to ``n_evals`` cost evaluations
    (the first at ``x``, as scipy counts ``max_nfev``). ``retract(x, delta)`` must return a
    feasible point; ``at_bounds(x) -> (lo, hi)`` masks coordinates held at a bound, which
    are left out of the step while the gradient pushes them outward (an active-set
    projection). Returns ``(x, cost(x), lam)``."""
    c, H, g = normal(x)
    evals = 1
    while evals < n_evals:
        delta = _damped_step(H, g, lam, x, at_bounds)
        if delta is None:
            break
        if not np.all(np.isfinite(delta)):
            lam = min(lam * 10.0, _LAM_MAX)
            evals += 1
            continue
        xc = retract(x, delta)
        cc = cost(xc)
        evals += 1
        if cc < c:
            x, c = xc, cc
            lam = max(lam * 0.1, _LAM_MIN)
            if evals < n_evals:
                c, H, g = normal(x)
        else:
            lam = min(lam * 10.0, _LAM_MAX)
    return x, c, lam


def _rotz45() -> np.ndarray:
    s = np.sqrt(0.5)
    return np.array([[s, -s, 0.0], [s, s, 0.0], [0.0, 0.0, 1.0]])


def _dual_factor(e: float) -> float:
    """Scale factor of the reference's 45-degree dual (piecewise linear in e; 1 at e = 1,
    sqrt(2) for a square section, 1/sqrt(2) for a diamond)."""
    if e <= 1.0:
        return (1.0 - np.sqrt(2.0)) * e + np.sqrt(2.0)
    return (np.sqrt(2.0) / 2.0 - 1.0) * e + 2.0 - np.sqrt(2.0) / 2.0


def switch_candidates(sq: SQ, similarity=(0.8, 1.2)) -> list[SQ]:
    """The reference's local-minimum escapes, in its order: the two cyclic axis
    permutations (shape exponents swapped), then a 45-degree "dual" about each axis whose
    two cross-section scales are similar (ratio within ``similarity``)."""
    (e1, e2), (ax, ay, az), R, t = sq.shape, sq.scale, sq.rotation, sq.translation
    R1 = np.roll(R, 2, axis=1)  # columns (y, z, x)
    R2 = np.roll(R, 1, axis=1)  # columns (z, x, y)
    out = [
        SQ(np.array([e2, e1]), np.array([ay, az, ax]), R1, t),
        SQ(np.array([e2, e1]), np.array([az, ax, ay]), R2, t),
    ]
    ratio = np.array([ay / ax, az / ay, ax / az])
    similar = (ratio > similarity[0]) & (ratio < similarity[1])
    rz = _rotz45()
    if similar[0]:
        s = _dual_factor(e2) * min(ax, ay)
        out.append(SQ(np.array([e1, 2.0 - e2]), np.array([s, s, az]), R @ rz, t))
    if similar[1]:
        s = _dual_factor(e1) * min(ay, az)
        out.append(SQ(np.array([e2, 2.0 - e1]), np.array([s, s, ax]), R1 @ rz, t))
    if similar[2]:
        s = _dual_factor(e1) * min(az, ax)
        out.append(SQ(np.array([e2, 2.0 - e1]), np.array([s, s, ay]), R2 @ rz, t))
    return out


@dataclass
class FitResult:
    sq: SQ
    valid: np.ndarray  # (6,) bool, Region.validity of the final primitive
    n_in_ok: int  # voxels inside the primitive whose target is <= 0 or already fitted
    n_in_out: int  # voxels inside the primitive whose target is > 0
    n_in_shape: int  # voxels inside the primitive whose target is <= 0
    fitted: np.ndarray  # flat indices: phi < nan_range and target <= 0


def fit_superquadric_tsdf(region: Region, x0: SQ, s: FitSettings) -> FitResult:
    """The reference's ``fitSuperquadricTSDF``: EM over the voxels with ``|phi| < 3T``."""
    T = s.truncation
    x = x0
    cost, switched, sigma2, lam = 0.0, 0, float(np.exp(T) ** 2), LM_LAMBDA0
    n_evals = int(s.max_opti_iter)

    def retract(sq, delta):
        return region.project(sq.retract(delta), T)

    def at_bounds(sq):
        return region.at_bounds(sq, T)

    for it in range(1, int(s.max_iter) + 1):
        if not region.validity(x, T).all():
            break
        band = s.active_multiplier * T
        pts, tgt, _ = region.gather(x, band)
        phi = x.sdf(pts)
        act = np.abs(phi) < band
        pts, tgt, phi = pts[act], tgt[act], phi[act]
        weight = inlier_weight(tgt, phi, sigma2, s.w, T)
        prob = _Problem(pts, tgt, weight, T)
        x_n, cost_n, lam = lm_steps(prob.normal, prob.cost, retract, region.project(x, T),
                                    n_evals, lam, at_bounds)
        n_act, w_sum = max(len(tgt), 1), max(float(weight.sum()), 1e-10)
        sigma2_n = cost_n / w_sum
        cost_avg = cost_n / n_act
        rel = abs(cost - cost_avg) / max(cost_avg, 1e-10)
        if (cost_avg < s.tolerance and it > 1) or (
            rel < s.relative_tolerance and switched >= s.max_switch and it > s.iter_min
        ):
            x = x_n
            break
        if rel < s.switch_tolerance and it != 1 and switched < s.max_switch:
            success = False
            cands = switch_candidates(x, s.similarity)
            ccost = np.array([prob.cost(c) for c in cands])
            for i in np.argsort(ccost, kind="stable"):
                if not np.isfinite(ccost[i]):
                    continue
                xs, cs, lam_s = lm_steps(prob.normal, prob.cost, retract,
                                         region.project(cands[i], T), n_evals, lam,
                                         at_bounds)
                if cs / n_act < min(cost_avg, cost):
                    x, cost, sigma2, lam = xs, cs / n_act, cs / w_sum, lam_s
                    success = True
                    break
            if not success:
                x, cost, sigma2 = x_n, cost_avg, sigma2_n
            switched += 1
        else:
            x, cost, sigma2 = x_n, cost_avg, sigma2_n

    pts, tgt, flat = region.gather(x, max(s.nan_range, 0.0), keep_nan=True)
    phi = x.sdf(pts)
    t_in = tgt[phi <= 0.0]
    occ = phi < s.nan_range
    return FitResult(
        sq=x,
        valid=region.validity(x, T),
        n_in_ok=int(np.sum((t_in <= 0) | np.isnan(t_in))),
        n_in_out=int(np.sum(t_in > 0)),
        n_in_shape=int(np.sum(t_in <= 0)),
        fitted=flat[occ & (tgt <= 0)],
    )
