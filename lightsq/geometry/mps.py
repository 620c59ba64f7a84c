"""Marching-Primitives (Liu et al., CVPR 2023), the overlapping-fill baseline.

An own implementation of the algorithm of the authors' code (github
ChirikjianLab/Marching-Primitives; we follow its Python port ``src/marching_primitives/
mps.py``, the newest code there, and note where the MATLAB ``MPS.m`` differs):

1. TSDF = clamp(sdf, -T, T), ``T = 1.2`` voxels. Voxels later marked "fitted" become NaN.
2. Marching: components (26-connectivity) of ``{tsdf <= 0.6^k * nanmin(tsdf)}``; fitted
   (NaN) voxels are never part of one. ``k`` starts at 0, goes up (to 8) only while no
   component has ``min_area`` voxels, and returns to 0 after every round that found some.
   Stop when the threshold rises above ``-0.3 T``, when ``k`` runs out, or after
   ``max_division - 1`` rounds.
3. Each component of a round is fitted against the same TSDF: active box = its bounding
   box padded by ``padding_size`` voxels (one more on the high side, as the reference),
   start ``e = (1, 1)``, ``R = I``, scale ``0.1 x`` box size, centre at the component voxel
   nearest to the floor of its centroid. If the fitted primitive leaves the box (an axis end
   point beyond the box by more than ``T``), the box is padded again on that side and the fit
   restarts, until the box touches the grid's border there.
4. Fit (:mod:`lightsq.geometry.mps_fit`): up to ``max_iter`` EM iterations over the voxels
   with ``|phi| < 3T``; outside voxels weigh 1, inside ones the inlier posterior with outlier
   prior ``w = 0.99``; ``sigma2`` from the weighted residual (starting at ``exp(T)^2``); a few
   LM steps per iteration; when the cost stalls (relative change < 0.1) up to two rounds of
   switches (axis permutations, 45-degree duals) are tried.
5. Accept unless more than 30 % of the voxels inside the primitive are outside the shape,
   or fewer than ``min_area`` inside it are inside (or fitted), or at most one is inside the
   shape. Accepted: the voxels with ``phi < nan_range`` and ``tsdf <= 0`` become fitted.
   Rejected: the component's voxels become fitted. No carving: primitives overlap freely,
   and fitted voxels are simply left out of later fits.

Deviations from the reference, and why:

- Parametrisation: log scales, a rotation increment ``R expm([w]x)`` and an analytic
  Jacobian instead of ZYX Euler angles with finite differences (our superquadric core).
  Shape exponents are clamped to ``[0.1, 1.9]`` instead of ``[0, 2]`` (the powers blow up at
  the reference's bounds). Scale and translation bounds are the reference's.
- Solver: Levenberg-Marquardt (Marquardt scaling, damping carried across the EM
  iterations of one fit, parameters held at a bound left out of the step while it pushes
  them outward, then clamped) with ``max_opti_iter`` cost evaluations per call, counted as
  scipy counts ``least_squares(method='trf', max_nfev=3)``, instead of a
  trust-region-reflective step. Local minima differ fit by fit, but on 16 random rotated
  boxes / superquadrics (40^3) and on a chair (100^3) the primitive counts and IoUs match a
  transcription of the reference run on the same SDFs (mean N 1.19 vs 1.25, IoU 0.962 vs
  0.961; chair N 23 vs 23, IoU 0.912 vs 0.918). The Jacobian is evaluated only on the
  ``|phi| < T`` band (elsewhere the clamped residual's rows are zero), and voxels are
  culled to the primitive's bounding box plus the band (exact: outside a primitive the
  radial distance is at least the Euclidean one).
- The starting scale is floored at ``T`` (the lower bound) so the first iteration's SDF is
  finite on degenerate boxes; with ``padding_size == 0`` a box is never re-grown (the
  reference would loop forever).
- Not copied: the reference's TSDF script dilates thin parts by about a voxel; we take the
  SDF as given. Grid: voxel centres of our :class:`Grid` (the reference puts samples on the
  range's end points; its "interval" is our voxel size).
- MATLAB ``MPS.m`` (vs the Python port followed here): ratio 0.8 instead of 0.6, stop at
  ``-0.01 T``, padding ``ceil(15 T / V)``, ``min_area = 5``, ``nan_range = 1.5 V``, and it
  updates the TSDF after each component rather than after each round.
"""

from __future__ import annotations

import logging
import math

import numpy as np
from scipy import ndimage
from threadpoolctl import threadpool_limits

from lightsq.geometry.grid import Grid
from lightsq.geometry.mps_fit import SQ, FitSettings, Region, fit_superquadric_tsdf

_log = logging.getLogger(__name__)

Primitive = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def _components(tsdf: np.ndarray, threshold: float, min_area: int):
    """Components (26-connectivity) of ``tsdf <= threshold`` with at least ``min_area``
    voxels, in label order: list of ``(voxel indices (n, 3), lo (3,), hi (3,))``."""
    labels, n = ndimage.label(tsdf <= threshold, structure=np.ones((3, 3, 3), dtype=bool))
    out = []
    for lab, sl in enumerate(ndimage.find_objects(labels), start=1):
        if sl is None:
            continue
        idx = np.argwhere(labels[sl] == lab)
        if len(idx) < min_area:
            continue
        offset = np.array([s.start for s in sl])
        idx += offset
        out.append((idx, idx.min(axis=0), idx.max(axis=0)))
    return out


def _start_point(grid: Grid, idx: np.ndarray) -> np.ndarray:
    """The voxel at the floor of the centroid if it is in the component, else the
    component's voxel nearest to it (first in scan order on ties)."""
    c = np.floor(idx.mean(axis=0)).astype(int)
    hit = np.all(idx == c, axis=1)
    if hit.any():
        return grid.point_of(c)
    k = int(np.argmin(np.sum((idx - c) ** 2, axis=1)))
    return grid.point_of(idx[k])


def _initial(grid: Grid, lo, hi, start, scale_init_ratio: float, truncation: float) -> SQ:
    scale = scale_init_ratio * (np.asarray(hi) - np.asarray(lo)) * grid.voxel
    return SQ(np.ones(2), np.maximum(scale, truncation), np.eye(3), start.copy())


def marching_primitives(
    sdf: np.ndarray,
    grid: Grid,
    *,
    truncation_voxels: float = 1.2,
    max_primitives: int | None = None,
    seed: int = 0,
    padding_size: int | None = None,
    min_area: int | None = None,
    max_division: int = 50,
    scale_init_ratio: float = 0.1,
    nan_range: float | None = None,
    w: float = 0.99,
    tolerance: float = 1e-6,
    relative_tolerance: float = 1e-4,
    switch_tolerance: float = 1e-1,
    max_switch: int = 2,
    iter_min: int = 2,
    max_opti_iter: int = 3,
    max_iter: int = 15,
    active_multiplier: float = 3.0,
    connectivity_ratio: float = 0.6,
    connectivity_levels: int = 9,
    stop_ratio: float = 0.3,
    max_outside_ratio: float = 0.3,
    similarity: tuple[float, float] = (0.8, 1.2),
    verbose: bool = False,
) -> list[Primitive]:
    """Marching-Primitives on a full SDF sampled at the voxel centres of ``grid``.

    Parameters (reference names in brackets; defaults are the reference's)
    ----------
    sdf : (r, r, r) float
        Signed distance at ``grid.centers()`` (indexing 'ij'), negative inside, in the
        grid's normalized frame; need not be truncated.
    truncation_voxels : TSDF truncation ``T`` in voxels (reference: 1.2).
    max_primitives : stop once this many primitives are accepted (not in the reference;
        ``None`` = no limit).
    seed : unused; the algorithm is deterministic. Kept for a uniform interface.
    padding_size : [paddingSize] voxels added around a component's bounding box, and
        added again on a side the primitive leaves; default ``ceil(12 T / V)``.
    min_area : [minArea] minimum component size in voxels, and minimum number of voxels
        inside an accepted primitive; default ``ceil(r / 20)``.
    max_division : [maxDivision] rounds of marching are limited to ``max_division - 1``.
    scale_init_ratio : [scaleInitRatio] initial scales as a fraction of the box size.
    nan_range : [nanRange] voxels with ``phi < nan_range`` (and inside the shape) count as
        fitted after an accepted fit; default ``0.5 V``.
    w : [w] outlier prior of the EM weights of voxels inside the shape.
    tolerance : [tolerance] stop a fit when the mean squared residual is below this.
    relative_tolerance : [relative_tolerance] stop when the relative cost change is below
        this, after ``max_switch`` switch rounds and ``iter_min`` iterations.
    switch_tolerance : [switch_tolerance] try switches when the relative cost change is
        below this.
    max_switch : [maxSwitch] rounds of switches per fit.
    iter_min : [iter_min] see ``relative_tolerance``.
    max_opti_iter : [maxOptiIter / max_nfev] cost evaluations per LM call (the first at the
        start point, so 3 allows two steps).
    max_iter : [maxIter] EM iterations per fit.
    active_multiplier : [activeMultiplier] voxels with ``|phi| < active_multiplier * T``
        take part in a fit.
    connectivity_ratio, connectivity_levels : the threshold is
        ``connectivity_ratio**k * nanmin(tsdf)``, ``k < connectivity_levels`` (reference's
        hard-coded 3/5 and 9).
    stop_ratio : stop when the threshold is above ``-stop_ratio * T`` (hard-coded 0.3).
    max_outside_ratio : reject a primitive with more than this fraction of its inside voxels
        outside the shape (hard-coded 0.3).
    similarity : scale-ratio range that triggers a 45-degree dual switch (hard-coded).
    verbose : [verbose] log each round and each fit at INFO level (reference default: on).

    Returns
    -------
    list of ``(shape (2,), scale (3,), rotation (3, 3), translation (3,))`` float64 arrays,
    in acceptance order; a point ``x`` is inside when ``f(R.T (x - t)) <= 1``.
    """
    del seed
    sdf = np.asarray(sdf, dtype=np.float64)
    if sdf.shape != grid.shape:
        raise ValueError(f"sdf has shape {sdf.shape}, grid expects {grid.shape}")
    if not np.all(np.isfinite(sdf)):
        raise ValueError("sdf has non-finite values")
    r, V = grid.resolution, grid.voxel
    T = truncation_voxels * V
    pad = int(math.ceil(12 * truncation_voxels - 1e-9)) if padding_size is None else int(padding_size)
    min_area = int(math.ceil(r / 20)) if min_area is None else int(min_area)
    settings = FitSettings(
        truncation=T, w=w, tolerance=tolerance, relative_tolerance=relative_tolerance,
        switch_tolerance=switch_tolerance, max_switch=max_switch, iter_min=iter_min,
        max_opti_iter=max_opti_iter, max_iter=max_iter, active_multiplier=active_multiplier,
        nan_range=0.5 * V if nan_range is None else float(nan_range),
        similarity=tuple(similarity),
    )
    tsdf = np.clip(sdf, -T, T)
    log = _log.info if verbose else _log.debug
    ratios = connectivity_ratio ** np.arange(connectivity_levels)
    ratios[0] = 1.0
    out: list[Primitive] = []
    with threadpool_limits(1):
        pointer, n_region, division = 0, 1, 1
        while division < max_division:
            if pointer != 0 and n_region != 0:
                pointer = 0
            if np.all(np.isnan(tsdf)):
                break
            threshold = ratios[pointer] * float(np.nanmin(tsdf))
            if threshold > -stop_ratio * T:
                break
            comps = _components(tsdf, threshold, min_area)
            n_region = len(comps)
            if n_region == 0:
                if pointer < connectivity_levels - 1:
                    pointer += 1
                    continue
                break
            log(f"round {division}: threshold {threshold / T:.3f} T, {n_region} regions")
            updates = []
            for i, (idx, cmin, cmax) in enumerate(comps):
                res = _fit_component(grid, tsdf, idx, cmin, cmax, pad, settings,
                                     scale_init_ratio)
                n_tot = res.n_in_ok + res.n_in_out
                outside = res.n_in_out / n_tot if n_tot > 0 else 1.0
                rejected = (outside > max_outside_ratio or res.n_in_ok < min_area
                            or res.n_in_shape <= 1)
                log(f"  region {i + 1}/{n_region} ({len(idx)} voxels): outside {outside:.3f}, "
                    f"inside {res.n_in_shape}, {'REJECTED' if rejected else 'ACCEPTED'}")
                if rejected:
                    updates.append(np.ravel_multi_index(idx.T, tsdf.shape))
                else:
                    updates.append(res.fitted)
                    q = res.sq
                    out.append((q.shape.copy(), q.scale.copy(), q.rotation.copy(),
                                q.translation.copy()))
                    if max_primitives is not None and len(out) >= max_primitives:
                        return out
            for u in updates:
                tsdf.flat[u] = np.nan
            division += 1
    return out


def _fit_component(grid, tsdf, idx, cmin, cmax, pad, settings, scale_init_ratio):
    """Fit one component, re-growing its box on every side the primitive leaves."""
    last = grid.resolution - 1
    lo = np.maximum(cmin - pad, 0)
    hi = np.minimum(cmax + 1 + pad, last)
    start = _start_point(grid, idx)
    while True:
        region = Region(grid, tsdf, lo, hi)
        x0 = _initial(grid, lo, hi, start, scale_init_ratio, settings.truncation)
        res = fit_superquadric_tsdf(region, x0, settings)
        if res.valid.all() or pad == 0:
            return res
        bad_lo, bad_hi = ~res.valid[:3], ~res.valid[3:]
        if np.any(lo[bad_lo] == 0) or np.any(hi[bad_hi] == last):
            return res
        lo = np.where(bad_lo, np.maximum(lo - pad, 0), lo)
        hi = np.where(bad_hi, np.minimum(hi + pad, last), hi)
