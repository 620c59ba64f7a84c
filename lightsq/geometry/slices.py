"""Structure-aware slice-plane generation (§3.3.1, "Structure-Aware Slice Plane Generation").

Every axis-aligned slice ``i`` of the interior ``{sdf < 0}`` is scored by the
second-order difference of its cross-sectional area ``A_i`` and the change in its number
of connected components ``N_i``; the best-scoring ones become the candidate cutting
planes of the convex split (:mod:`lightsq.geometry.mcts`).

Plane convention
----------------
``Plane(axis=a, index=i)`` lies on the *lower face* of slice ``i`` along axis ``a``, i.e.
between slices ``i - 1`` and ``i``, at coordinate ``position = -1 + V i``. Voxels with index
``< i`` along ``a`` are on its negative side, voxels with index ``>= i`` on its positive side
(:meth:`Plane.side`). This is where ``Delta N_i = |N_i - N_{i-1}|`` lives, and a cut there
puts slice ``i`` wholly on one side.

Choices where the paper is silent
---------------------------------
* Borders of ``M_i``: slices outside the grid count as ``A = 0``. Near the ends of the
  shape the window-3 kernel answers to the shape's own tips (a sphere cap scores as high as
  a neck), so ``M_i`` is used only where its window ``i-3..i+3`` lies within the shape's
  extent on that axis, and a plane is a candidate only if at least ``margin`` (3, the
  window) interior slices lie on each side of it; this also enforces "the plane separates
  interior voxels on both sides".
* Sign of ``M_i`` (``sign=``): ``M_i > 0`` where the area dips below its surroundings, i.e.
  at a concave kink of ``A`` -- a neck, or the narrow side of a step where a thin part enters
  a wide one. Two convex parts glued together meet in such a concave crease, while inside a
  convex part ``A`` is concave (``sqrt(A)`` is, by Brunn-Minkowski) and ``M_i < 0``. Default
  ``"positive"`` uses ``max(M_i, 0)``; ``"abs"`` uses ``|M_i|``.
* Localisation (``refine=``): ``M_i`` is slice-centred and, on a step of ``A``, peaks 1.5
  slices into the narrower side. A candidate proposed by its area term is therefore moved
  to the face where the slab that looks like slice ``i`` (areas within 20 % of ``A_i``)
  meets the other part, searching at most ``refine`` slices towards the side whose area
  differs most: the step face itself, or the face of slice ``i`` that faces the wider
  part on a kink (a sphere meeting a bar). 0 disables.
* Normalisation (``normalize=``): ``M~ = M+ / max M+`` and ``DeltaN~ = DeltaN / max DeltaN``, the
  maxima taken over the candidate slices of all three axes (``"global"``, default, so axes
  compare) or of each axis (``"axis"``); a zero maximum gives zero scores.
* Connectivity of ``N_i``: 8-connected in the slice (the 2-D trace of the 26-connectivity
  used for 3-D parts).
* ``K`` (``per_axis=``): ``K`` planes per axis (default, 3K = 18 candidates, like a
  CoACD-style search that needs cuts along every axis) or ``K`` overall.
* Spacing ``delta``: two planes on the same axis are at least ``delta`` apart in normalized
  units (``round(delta / V)`` slices, 5 at 100^3); planes on different axes never conflict.
  Only slices with ``S_i > 0`` are selected, so a convex shape may get no plane at all.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from .grid import Grid

_KERNEL = np.array([1.0, 1.0, -1.0, -2.0, -1.0, 1.0, 1.0])   # M_i (§3.3.1), offsets -3..3


@dataclass(frozen=True)
class Plane:
    """An axis-aligned cutting plane on the lower face of slice ``index``.

    Attributes
    ----------
    axis : int
        0, 1, 2 for x, y, z.
    index : int
        Voxels with index ``>= index`` along ``axis`` are on the positive side.
    position : float
        Coordinate of the plane, ``-1 + V index``.
    score : float
        Saliency ``S_i`` (0 for uniform planes).
    """

    axis: int
    index: int
    position: float
    score: float = 0.0

    def side(self, indices) -> np.ndarray:
        """Which side voxels lie on.

        Parameters
        ----------
        indices : (n, 3) int voxel indices

        Returns
        -------
        (n,) bool, True on the positive side (``index >= self.index``).
        """
        return np.asarray(indices)[..., self.axis] >= self.index

    def side_of_points(self, points) -> np.ndarray:
        """Side of points in normalized coordinates, ``(n, 3) -> (n,) bool``."""
        return np.asarray(points)[..., self.axis] >= self.position


@dataclass(frozen=True)
class SliceScores:
    """Per-slice terms on the three axes, each ``(3, r)``.

    Attributes
    ----------
    scores : float
        ``S_i`` (0 where not admissible).
    area_term : float
        ``M~_i``, normalized ``max(M_i, 0)`` (or ``|M_i|``).
    count_term : float
        ``DeltaN~_i``, normalized ``|N_i - N_{i-1}|``.
    areas : int
        ``A_i``.
    components : int
        ``N_i``.
    admissible : bool
        Faces with ``margin`` interior slices on each side.
    """

    scores: np.ndarray
    area_term: np.ndarray
    count_term: np.ndarray
    areas: np.ndarray
    components: np.ndarray
    admissible: np.ndarray


def slice_areas(interior: np.ndarray, axis: int) -> np.ndarray:
    """``A_i``: interior voxels on every slice along ``axis``, ``(r,)`` int."""
    other = tuple(a for a in range(3) if a != axis)
    return interior.sum(axis=other)


def second_difference(area: np.ndarray) -> np.ndarray:
    """``M_i = sum_{j=1..3} (A_{i-j} + A_{i+j}) - 2 (A_{i-1} + A_i + A_{i+1})``.

    Parameters
    ----------
    area : (r,) slice areas; slices beyond the grid count as 0.

    Returns
    -------
    (r,) float
    """
    padded = np.concatenate([np.zeros(3), np.asarray(area, np.float64), np.zeros(3)])
    return np.correlate(padded, _KERNEL, mode="valid")


def slice_components(interior: np.ndarray, axis: int) -> np.ndarray:
    """``N_i``: 8-connected components of the interior on every slice, ``(r,)`` int."""
    structure = np.zeros((3, 3, 3), bool)
    sl = [slice(None)] * 3
    sl[axis] = 1
    structure[tuple(sl)] = True                        # connect within a slice only
    labels, n = ndimage.label(interior, structure=structure)
    if n == 0:
        return np.zeros(interior.shape[axis], np.int64)
    first = np.zeros(n + 1, np.int64)
    nz = np.nonzero(labels)
    first[labels[nz]] = nz[axis]
    return np.bincount(first[1:], minlength=interior.shape[axis])


def _admissible(area: np.ndarray, margin: int) -> np.ndarray:
    """Faces with at least ``margin`` interior slices on each side, ``(r,)`` bool."""
    occupied = np.nonzero(area > 0)[0]
    ok = np.zeros(len(area), bool)
    if len(occupied) == 0:
        return ok
    lo, hi = occupied[0], occupied[-1]
    m = max(int(margin), 1)
    ok[lo + m: hi + 2 - m] = True
    return ok


def _window_inside(area: np.ndarray, w: int) -> np.ndarray:
    """Slices whose window ``i-w..i+w`` lies within the shape's extent, ``(r,)`` bool."""
    occupied = np.nonzero(area > 0)[0]
    ok = np.zeros(len(area), bool)
    if len(occupied):
        ok[occupied[0] + w: occupied[-1] - w + 1] = True
    return ok


def saliency_scores(sdf: np.ndarray, *, alpha: float = 0.7, sign: str = "positive",
                    normalize: str = "global", margin: int = 3):
    """Per-slice saliency ``S_i = alpha M~_i + (1 - alpha) DeltaN~_i`` on all three axes.

    Parameters
    ----------
    sdf : (r, r, r) float, negative inside
    alpha : float
        Weight of the area term.
    sign : {"positive", "abs"}
        ``max(M_i, 0)`` or ``|M_i|``.
    normalize : {"global", "axis"}
        Maxima over all axes or per axis.
    margin : int
        Interior slices required on each side of a candidate.

    Returns
    -------
    SliceScores
    """
    if sign not in ("positive", "abs"):
        raise ValueError(f"sign must be 'positive' or 'abs', got {sign!r}")
    if normalize not in ("global", "axis"):
        raise ValueError(f"normalize must be 'global' or 'axis', got {normalize!r}")
    interior = np.asarray(sdf) < 0
    areas = np.stack([slice_areas(interior, a) for a in range(3)])
    ok = np.stack([_admissible(areas[a], margin) for a in range(3)])
    m = np.stack([second_difference(areas[a]) for a in range(3)])
    m = np.maximum(m, 0.0) if sign == "positive" else np.abs(m)
    m = np.where(np.stack([_window_inside(areas[a], 3) for a in range(3)]), m, 0.0)
    n = np.stack([slice_components(interior, a) for a in range(3)]).astype(np.float64)
    dn = np.abs(np.diff(n, axis=1, prepend=0.0))
    dn = np.where(ok, dn, 0.0)

    def norm(v):
        mx = v.max(axis=1, keepdims=True) if normalize == "axis" else v.max(keepdims=True)
        return np.divide(v, mx, out=np.zeros_like(v), where=mx > 0)

    m_t, dn_t = norm(m), norm(dn)
    return SliceScores(alpha * m_t + (1.0 - alpha) * dn_t, m_t, dn_t, areas,
                       n.astype(np.int64), ok)


def _refined(area: np.ndarray, ok: np.ndarray, i: int, window: int, rho: float = 0.2,
             steps: bool = False) -> int:
    """Face at which the area-term candidate slice ``i`` meets the neighbouring part.

    From slice ``i`` walk (at most ``window`` slices) towards the side whose area differs
    most from ``A_i`` (ties look one slice further) and stop before the first slice whose
    area differs from ``A_i`` by more than ``rho A_i``: the face there separates the slab
    that looks like slice ``i`` from the other part. On a kink this is a face of slice ``i``
    itself; on a step, the step (the kernel peaks 1.5 slices away from it). Falls back to
    ``i`` when the face found is not admissible.

    With ``steps``, a walk that ends on no step (the face's jump ``|A_f - A_{f-1}|`` is at
    most ``rho A_i``) gives way to the largest jump within ``window`` of slice ``i`` when
    one exceeds ``rho A_i`` (ties: the nearer face): where the narrow side tapers, as a
    head under a hat brim does, the walk follows the taper away from the step.
    """
    if window <= 0:
        return i
    r = len(area)
    a = area.astype(np.float64)
    at = lambda j: a[j] if 0 <= j < r else 0.0   # noqa: E731
    face = i
    step = 0
    for dist in range(1, window + 2):
        lo, hi = abs(at(i - dist) - a[i]), abs(at(i + dist) - a[i])
        if lo != hi:
            step = 1 if hi > lo else -1
            break
    if step != 0:
        j = i
        for _ in range(window):
            if abs(at(j + step) - a[i]) > rho * a[i]:
                break
            j += step
        face = j + 1 if step > 0 else j
    jump = lambda f: abs(at(f) - at(f - 1))       # noqa: E731
    if steps and jump(face) <= rho * a[i]:
        found = [f for f in range(max(1, i - window), min(r, i + window + 2))
                 if ok[f] and jump(f) > rho * a[i]]
        if found:
            face = max(found, key=lambda f: (jump(f), -abs(f - i)))
    return face if 0 <= face < r and ok[face] else i


def _select(candidates, k: int, spacing: int, per_axis: bool, grid: Grid) -> list[Plane]:
    """Greedy top-``k`` with a minimum same-axis spacing (stable tie-break by axis, index)."""
    candidates = sorted(candidates, key=lambda c: (-c[0], c[1], c[2]))
    chosen: list[tuple[int, int, float]] = []
    count = [0, 0, 0]
    for score, axis, face in candidates:
        if (count[axis] if per_axis else len(chosen)) >= k:
            continue
        if any(a == axis and abs(f - face) < spacing for a, f, _ in chosen):
            continue
        chosen.append((axis, face, score))
        count[axis] += 1
    return [Plane(a, int(f), float(-1.0 + grid.voxel * f), float(s)) for a, f, s in chosen]


def saliency_planes(sdf: np.ndarray, grid: Grid, *, alpha: float = 0.7, k: int = 6,
                    min_spacing: float = 0.1, per_axis: bool = True,
                    normalize: str = "global", sign: str = "positive", refine: int = 2,
                    refine_steps: bool = False, margin: int = 3) -> list[Plane]:
    """Top-``K`` structural-saliency planes (§3.3.1, ``M_i``, ``Delta N_i``, ``S_i``).

    Parameters
    ----------
    sdf : (r, r, r) float
        Signed distance on ``grid``, negative inside.
    grid : Grid
    alpha : float
        ``alpha`` of ``S_i`` (paper: 0.7).
    k : int
        ``K`` (paper: 6), per axis if ``per_axis`` else overall.
    min_spacing : float
        ``delta`` in normalized units (paper: 0.1), between planes on the same axis.
    per_axis : bool
        ``K`` planes on each axis (default) or ``K`` in total.
    normalize : {"global", "axis"}
        How ``M~`` and ``DeltaN~`` are normalized (see the module notes).
    sign : {"positive", "abs"}
        Which part of ``M_i`` marks a junction.
    refine : int
        Snap each candidate to the strongest area change within this many faces.
    refine_steps : bool
        Let a step of the area within ``refine`` win over a walk that found none
        (:func:`_refined`).
    margin : int
        Interior slices required on each side of a plane.

    Returns
    -------
    list of Plane
        Best first (ties: lower axis, then lower index); ``score`` is ``S_i`` of the slice
        that proposed it.
    """
    t = saliency_scores(sdf, alpha=alpha, sign=sign, normalize=normalize, margin=margin)
    scores, areas, ok, m_part = t.scores, t.areas, t.admissible, t.area_term
    cands = []
    for a in range(3):
        for i in np.nonzero(ok[a] & (scores[a] > 0))[0]:
            face = int(i)
            if m_part[a, i] > 0:              # the area term is slice-centred: localise it
                face = _refined(areas[a], ok[a], face, refine, steps=refine_steps)
            cands.append((float(scores[a, i]), a, face))
    spacing = max(1, int(round(min_spacing / grid.voxel)))
    return _select(cands, k, spacing, per_axis, grid)


def uniform_planes(sdf: np.ndarray, grid: Grid, *, n_per_axis: int = 6,
                   margin: int = 1) -> list[Plane]:
    """Evenly spaced planes across the shape's extent on each axis (CoACD-style ablation).

    On every axis the interior spans slices ``lo..hi``; the planes sit on faces
    ``round(lo + (hi + 1 - lo) j / (n + 1))``, ``j = 1..n``, deduplicated, keeping only
    faces with ``margin`` interior slices on each side.

    Parameters
    ----------
    sdf : (r, r, r) float, negative inside
    grid : Grid
    n_per_axis : int
    margin : int

    Returns
    -------
    list of Plane
        Score 0, sorted by (axis, index).
    """
    interior = np.asarray(sdf) < 0
    planes = []
    for a in range(3):
        area = slice_areas(interior, a)
        ok = _admissible(area, margin)
        occ = np.nonzero(area > 0)[0]
        if len(occ) == 0:
            continue
        lo, hi = int(occ[0]), int(occ[-1])
        faces = {int(round(lo + (hi + 1 - lo) * j / (n_per_axis + 1)))
                 for j in range(1, n_per_axis + 1)}
        planes += [Plane(a, f, float(-1.0 + grid.voxel * f), 0.0)
                   for f in sorted(faces) if ok[f]]
    return planes
