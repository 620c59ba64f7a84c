"""Fitting one superquadric to a (carved) SDF: EM weights (Eq. 5) + Levenberg-Marquardt.

Each EM iteration recomputes the weights ``lambda_x`` of Eq. (5) (the relaxed form with
the coverage prior ``w = 1/N~`` and constant ``C``), takes a few LM steps on the weighted
TSDF residual over the active neighbourhood ``V_a(theta)`` (the voxels of the primitive's
bounding box grown by a band), then updates ``sigma^2`` in closed form with the floor
``tau^2`` (Appendix).

Choices the paper leaves open (each a :class:`FitConfig` option):

* The matching term is the unnormalised Gaussian ``exp(-r^2 / 2 sigma^2)``, which "ranges
  between 0 and 1" as §3.2 says; ``normalized_pdf=True`` uses the normalised density.
* A residual clamped to one voxel gives gradients only in a one-voxel band, so a fit
  started inside a part grows about a voxel per step and stalls. The truncation used
  *during the fit* is annealed from ``tau_start`` down to ``tau_end`` voxels (the target is
  re-clamped from the full SDF at each level); carving and evaluation use ``tau = V``.
* The initial guess is the second moments of the component's voxels near its deepest
  point (not a bare inscribed sphere), see :func:`moment_init`.
* Marquardt's damping scales each step by the diagonal of the Gauss-Newton matrix,
  floored at a millionth of its largest entry, so that a direction the residuals do not
  see (a turn about a round part's axis) gets no step.

The loop runs as one compiled call (:func:`lightsq.geometry.fitkernels.fit_loop`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import fitkernels, sqkernels
from . import superquadric as sq
from .grid import Grid


@dataclass(frozen=True)
class FitConfig:
    """Parameters of the single-superquadric fit."""

    w: float = 0.02  # coverage prior 1/N~ (Appendix: N~ = 50)
    C: float = 1.0  # weight of the inside-voxel decay term
    normalized_pdf: bool = False
    n_iter: int = 16  # EM iterations
    lm_steps: int = 2  # LM steps per EM iteration
    tau_start: float = 4.0  # annealed fit truncation, in voxels
    tau_end: float = 1.0
    band: float = 2.0  # active region: primitive box grown by band * tau
    min_scale: float = 0.5  # in voxels; scales below are clamped
    max_scale: float = 2.0  # in units of the normalized cube's half-size


@dataclass
class SQState:
    """Mutable fit state: shape, log-scales, rotation, translation."""

    eps: np.ndarray
    log_a: np.ndarray
    R: np.ndarray
    t: np.ndarray

    def params(self):
        return self.eps, np.exp(self.log_a), self.R, self.t

    def kernel_args(self):
        """``(e1, e2, log_a, R, t)`` as the compiled kernels take them."""
        return (float(self.eps[0]), float(self.eps[1]), np.ascontiguousarray(self.log_a, float),
                np.ascontiguousarray(self.R, float), np.ascontiguousarray(self.t, float))

    def copy(self) -> "SQState":
        return SQState(self.eps.copy(), self.log_a.copy(), self.R.copy(), self.t.copy())

    def stepped(self, d: np.ndarray, lo: float, hi: float) -> "SQState":
        return SQState(
            sq.clamp_shape(self.eps + d[0:2]),
            np.clip(self.log_a + d[2:5], lo, hi),
            sq.rotation_from_increment(self.R, d[5:8]),
            self.t + d[8:11],
        )


def box_of(state: SQState, pad: float):
    """World-aligned bounding box ``(lo, hi)`` of the primitive grown by ``pad``."""
    half = np.abs(state.R) @ np.exp(state.log_a) + pad
    return state.t - half, state.t + half


def moment_init(points: np.ndarray, center: np.ndarray, radius: float, voxel: float,
                reach: float | None = None, settle_ties: bool = False) -> SQState:
    """Initial superquadric from the second moments of ``points`` near ``center``.

    Parameters
    ----------
    points : (n, 3) float
        Centres of the component's voxels.
    center : (3,) float
        Its deepest voxel (centre of the maximal inscribed sphere).
    radius : float
        The inscribed sphere's radius (depth of ``center``).
    reach : float, optional
        Only voxels this close to the centre count; default ``2 radius + 2 voxels``, the
        neighbourhood of a fill component's deepest point. ``inf`` uses all of them (a
        near-convex part of the block stage).
    settle_ties : bool
        Turn axes whose moments tie to the smallest bounding rectangle of the points
        (:func:`_settle_ties`); for a whole part's start (block stage).

    Notes
    -----
    A uniform box of half size ``a`` has variance ``a^2/3`` along its axis, which sets
    the scales. Scales never fall below the inscribed radius.
    """
    reach = 2.0 * radius + 2.0 * voxel if reach is None else reach
    near = points[np.sum((points - center) ** 2, axis=1) <= reach * reach]
    if len(near) < 8:
        return SQState(np.ones(2), np.log(np.full(3, max(radius, voxel))), np.eye(3), center.copy())
    mean = near.mean(axis=0)
    cov = np.cov((near - mean).T) + np.eye(3) * (voxel * voxel / 12.0)
    vals, vecs = np.linalg.eigh(cov)
    if settle_ties:
        vecs = _settle_ties(near - mean, vals, vecs)
    if np.linalg.det(vecs) < 0:
        vecs[:, 0] = -vecs[:, 0]
    scales = np.maximum(np.sqrt(3.0 * np.maximum(vals, 0.0)), max(radius, voxel))
    return SQState(np.ones(2), np.log(scales), vecs, mean)


def _settle_ties(d: np.ndarray, vals: np.ndarray, vecs: np.ndarray, tol: float = 0.1,
                 steps: int = 36) -> np.ndarray:
    """Principal axes where the second moments leave them free.

    Two moments within ``tol`` of each other (a square plate, a square bar) let the axes
    turn freely in their plane, and a box fitted from a turned start settles as a
    diamond. Each such pair is turned to the angle, of ``steps`` in a quarter turn, whose
    bounding rectangle of the points ``d`` (relative to their mean) is smallest: the
    sides of a square, any angle for a disc, to within half a step (1.25 degrees). Three
    tied moments (a cube) are settled pair by pair, which can leave the axes off the
    edges: the plane of the first pair is itself arbitrary.
    """
    vecs = vecs.copy()
    theta = np.linspace(0.0, 0.5 * np.pi, steps, endpoint=False)
    c, s = np.cos(theta), np.sin(theta)
    for i, j in ((1, 2), (0, 1)):
        if vals[j] - vals[i] > tol * vals[j]:
            continue
        x, y = d @ vecs[:, i], d @ vecs[:, j]
        xr, yr = np.outer(x, c) + np.outer(y, s), np.outer(y, c) - np.outer(x, s)
        k = int(np.argmin(np.ptp(xr, axis=0) * np.ptp(yr, axis=0)))
        u, w = vecs[:, i].copy(), vecs[:, j].copy()
        vecs[:, i], vecs[:, j] = c[k] * u + s[k] * w, c[k] * w - s[k] * u
    return vecs


class Field:
    """The target SDF sampled on a grid, with box queries."""

    def __init__(self, sdf: np.ndarray, grid: Grid):
        self.sdf = sdf
        self.grid = grid

    def box(self, lo_point, hi_point, pad: int = 0):
        """Voxel centres ``(n, 3)``, SDF values ``(n,)`` and the index box."""
        lo, hi = self.grid.index_box(lo_point, hi_point, pad)
        if any(h <= l for l, h in zip(lo, hi)):
            return np.empty((0, 3)), np.empty(0), (lo, hi)
        pts = self.grid.centers(lo, hi)
        vals = self.sdf[lo[0]:hi[0], lo[1]:hi[1], lo[2]:hi[2]].reshape(-1).astype(np.float64)
        return pts, vals, (lo, hi)

    def shell(self, state: "SQState", width: float, pad: float):
        """The voxels of the primitive's bounding box grown by ``pad`` whose radial SDF
        is below ``width`` in magnitude: centres ``(m, 3)``, ``phi`` and SDF values.

        One compiled pass over the box (:func:`lightsq.geometry.sqkernels.shell`),
        instead of gathering every centre and evaluating it.
        """
        lo, hi = self.grid.index_box(*box_of(state, pad))
        return sqkernels.shell(self.sdf, np.array(lo, dtype=np.int64),
                               np.array(hi, dtype=np.int64), self.grid.voxel,
                               *state.kernel_args(), float(width))


def fit_superquadric(field: Field, init: SQState, cfg: FitConfig) -> SQState:
    """Fit one superquadric to ``field`` from ``init`` (EM + LM, annealed truncation).

    The active neighbourhood ``V_a(theta)`` of an EM iteration is the shell
    ``|phi_theta| < band * tau`` inside the primitive's grown bounding box: outside it
    both the model and the target are saturated at the same or a fixed value, so those
    voxels add neither gradient nor change in cost while the LM steps move the surface by
    less than the shell's half-width. Returns the fitted state; the caller decides
    whether to accept it.
    """
    V = field.grid.voxel
    eps, log_a, R, t = fitkernels.fit_loop(
        np.ascontiguousarray(field.sdf), V, field.grid.resolution, *_as_floats(init.eps, init.log_a, init.R, init.t),
        int(cfg.n_iter), int(cfg.lm_steps), float(cfg.tau_start), float(cfg.tau_end),
        float(cfg.band), float(np.log(cfg.min_scale * V)), float(np.log(cfg.max_scale)),
        float(cfg.w), float(cfg.C), bool(cfg.normalized_pdf))
    return SQState(eps, log_a, R, t)


def _as_floats(*arrays):
    return tuple(np.ascontiguousarray(a, dtype=np.float64) for a in arrays)
