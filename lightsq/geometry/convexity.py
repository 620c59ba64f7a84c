"""Concavity of voxel parts (the cost that drives the convex split of §3.3.1).

Light-SQ builds on CoACD, whose concavity of a part ``S`` is
``max(h(S), k R_v(S))``: a Hausdorff distance between ``S`` and its convex hull and a
volume surrogate ``R_v = cbrt(3 |Vol(CH(S)) - Vol(S)| / (4 pi))`` with ``k = 0.3``, both
lengths in the frame where the shape fills ``[-1, 1]^3`` (CoACD's default threshold is
0.05 in that frame). This module computes those two terms *digitally*, on voxel parts, and
optionally a third one from the shape's SDF:

* **Hull.** ``CH`` is the convex hull of the part's voxel *centres* (lattice points), and
  volumes are counted in lattice points: ``Vol(CH) = #(CH ∩ Z^3) V^3`` and
  ``Vol(S) = n V^3``. With this count the concavity of every digitised convex body is
  exactly 0 (a part ``S = K ∩ Z^3`` with ``K`` convex has ``CH(S) ∩ Z^3 = S``): a full box,
  a voxelised sphere or a tilted slab all score 0, whatever the resolution, while the
  hull of voxel corners would charge a sphere its staircase and the continuous hull volume
  of the centres would make a box look *larger* than its hull.
* **Volume term** ``R_v``: ``cbrt(3 (#(CH ∩ Z^3) - n) V^3 / (4 pi))`` (a length, CoACD's form;
  the plain ratio ``1 - n / #(CH ∩ Z^3)`` is reported too, see :func:`concavity_terms`).
* **Hausdorff term** ``h``: the largest distance from a hull lattice point that is not a
  part voxel to the nearest part voxel, times ``V`` (CoACD's interior Hausdorff ``h_i``;
  it also sees a cavity that a hull-surface sample would miss).
* **Surface term** ``h_s`` (optional, needs the shape's SDF): CoACD's Hausdorff distance is
  two-sided, and its other side, from the part's surface to the hull's, is the one that
  sees a sharp concave crease (a hat's brim on a head). Lattice points cannot: voxel
  centres sit up to a voxel inside the surface and the hull of centres inside the true
  hull, so a crease loses about two voxels of depth (a snowman's hat-on-head crease,
  0.08 deep, measures 0.035 digitally and passes CoACD's 0.05). ``h_s`` takes the part's
  voxels on the shape's surface, moves each onto the zero level set along the SDF's
  gradient (:func:`~lightsq.geometry.voxelparts.surface_offsets`), and measures the largest depth of those points
  inside the convex hull of the points and the part's lattice. Points on a convex surface
  are on that hull, so convex parts still score (nearly) 0; cut faces are planes of the
  hull, and points near them are not measured (:func:`_surface_depth`).

All terms are lengths in normalized units, so small parts have small concavity: a
sliver never looks concave enough to be cut again, unlike with a relative ratio.

Speed: for the lattice hull Qhull gets only the voxels that are extreme on every lattice
line through them along the axes and the diagonals (every hull vertex is one;
typically tens of points); the lattice points
inside the hull are counted column by column from the facet planes; ``h`` is an exact
distance transform of the part's box (:mod:`lightsq.geometry.edt`,
:func:`_max_distance`). ``h_s`` wraps all the part's surface points (thousands) and finds
the deepest by bounds (:func:`_surface_depth`). :class:`PartHull` splits the work so that
a search can rank cuts by the cheap ``k R_v`` before paying for ``h`` and ``h_s``.

Degenerate parts never raise: fewer than 4 voxels, a line, or a set Qhull cannot wrap
(coplanar lattice points off the axes) have concavity 0, surface term included; a part
one voxel thick along an axis is extruded to two layers, so a flat L-shaped plate is
still seen as concave.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.spatial import ConvexHull, QhullError, cKDTree

from . import edt, hullkernels
from .voxelparts import box_slices, crop, cut_faces

_K_RV = 0.3           # CoACD's weight of the volume term
_CUT_BAND = 2         # voxels next to a cut face that the surface term does not measure
_EPS = 1e-9


@dataclass(frozen=True)
class ConcavityTerms:
    """The pieces of the concavity of one part (lengths in normalized units).

    Attributes
    ----------
    n_voxels : int
        Part voxels ``n``.
    hull_voxels : int
        Lattice points (voxel centres) inside the convex hull of the part's centres.
    hausdorff : float
        ``h``: largest distance of a hull lattice point to the part, times ``V``.
    rv : float
        ``R_v = cbrt(3 (hull_voxels - n) V^3 / (4 pi))``.
    ratio : float
        ``1 - n / hull_voxels`` (dimensionless, for reporting).
    surface : float
        ``h_s``: largest depth of the part's surface points inside their hull (0 when no
        surface points were given).
    """

    n_voxels: int
    hull_voxels: int
    hausdorff: float
    rv: float
    ratio: float
    surface: float = 0.0

    def value(self, k: float = _K_RV) -> float:
        """Concavity ``max(h, h_s, k R_v)``."""
        return float(max(self.hausdorff, self.surface, k * self.rv))



def _hull_candidates(mask: np.ndarray) -> np.ndarray:
    """Voxels extreme on every lattice line through them along the axes and the diagonals
    (:func:`lightsq.geometry.hullkernels.line_extremes`): a superset of the hull vertices,
    ``(m, 3)``. A hull vertex of a lattice set is extreme along every line through it.
    """
    return hullkernels.line_extremes(np.ascontiguousarray(mask, dtype=np.bool_))


def _hull_mask(mask: np.ndarray) -> np.ndarray | None:
    """Lattice points of the box inside the convex hull of the part's voxel centres.

    Parameters
    ----------
    mask : (x, y, z) bool, cropped, at least 2 voxels along every axis

    Returns
    -------
    (x, y, z) bool, or None if Qhull cannot build a full-dimensional hull.
    """
    pts = _hull_candidates(mask).astype(np.float64)
    try:
        hull = ConvexHull(pts)
    except (QhullError, ValueError):
        return None
    # Coplanar triangles repeat a plane; the bounds are a min/max, so repeats cost nothing.
    eq = np.round(hull.equations, 9)
    X, Y, Z = mask.shape
    # facet a x + b y + c z + d <= 0:  z <= or >= (-d - a x - b y) / c  (sign of c)
    return hullkernels.lattice_in_hull(pts, np.ascontiguousarray(hull.simplices, np.int64),
                                       np.ascontiguousarray(eq), X, Y, Z, _EPS, 1e-6)



def _surface_depth(mask: np.ndarray, offsets: np.ndarray, cut: np.ndarray | None,
                   band: int = _CUT_BAND, chunk: int = 256) -> float:
    """Largest depth (voxels) of the part's surface points inside their convex hull.

    The hull is that of the points and the part's lattice hull candidates. Points within
    ``band`` voxels (inside the part) of a cut face, ``cut`` (:func:`~lightsq.geometry.voxelparts.cut_faces`), shape the
    hull but are not measured: a cut a voxel off a junction leaves a rim of the
    neighbouring piece, whose crease against the part is as deep as the cut is misplaced
    (twice as deep on a steep junction), and candidate planes are placed to a voxel at
    best.

    The depth of a point inside a convex polytope is its smallest distance to a facet
    plane; each point first gets an upper bound from the 8 facets with the nearest
    centroids, and exact depths are computed in bound order until no remaining bound can
    beat the best.
    """
    on = mask & np.isfinite(offsets[..., 0])
    if not on.any():
        return 0.0
    q = np.argwhere(on) + offsets[on].astype(np.float64)
    pts = np.vstack([_hull_candidates(mask).astype(np.float64), q])
    if cut is not None and band > 0 and cut.any():
        q = q[~ndimage.binary_dilation(cut, iterations=band, mask=mask)[on]]
        if len(q) == 0:
            return 0.0
    try:
        hull = ConvexHull(pts)
    except (QhullError, ValueError):
        return 0.0
    normal, offset = hull.equations[:, :3], hull.equations[:, 3]
    k = min(8, len(normal))
    _, facets = cKDTree(pts[hull.simplices].mean(axis=1)).query(q, k=k)
    facets = facets.reshape(len(q), k)
    bound = (-np.einsum("nkj,nj->nk", normal[facets], q) - offset[facets]).min(axis=1)
    order = np.argsort(-bound, kind="stable")
    best = 0.0
    for start in range(0, len(q), chunk):
        pick = order[start:start + chunk]
        if bound[pick[0]] <= best:
            break
        best = max(best, float((-(q[pick] @ normal.T) - offset).min(axis=1).max()))
    return best


def concavity_terms(part, *, voxel: float = 0.02,
                    surface: np.ndarray | None = None,
                    interior: np.ndarray | None = None) -> ConcavityTerms:
    """The volume, Hausdorff and surface terms of a part's concavity.

    Parameters
    ----------
    part : (X, Y, Z) bool mask, or (n, 3) int voxel indices
    voxel : float
        Voxel edge ``V`` in normalized units (``Grid.voxel``; 0.02 on the paper's 100^3 grid).
    surface : (X, Y, Z, 3) float, optional
        :func:`~lightsq.geometry.voxelparts.surface_offsets` of the shape on the part's grid; gives the surface term
        ``h_s`` (0 without it).
    interior : (X, Y, Z) bool, optional
        The whole shape, when the part is a piece of it: ``h_s`` does not measure near
        the faces it was cut along. Without it the part is the whole shape.

    Returns
    -------
    ConcavityTerms
    """
    lo, mask = crop(part)
    if interior is not None:
        interior = np.asarray(interior, bool)
    return PartHull(mask, voxel, surface, lo=lo, interior=interior).terms()


def concavity(part, *, voxel: float = 0.02, k: float = _K_RV,
              surface: np.ndarray | None = None, interior: np.ndarray | None = None) -> float:
    """Concavity ``max(h, h_s, k R_v)`` of a voxel part (CoACD's Eq. 4, computed digitally).

    Parameters
    ----------
    part : (X, Y, Z) bool mask, or (n, 3) int voxel indices
    voxel : float
        Voxel edge ``V`` in normalized units.
    k : float
        Weight of the volume term (CoACD: 0.3).
    surface : (X, Y, Z, 3) float, optional
        :func:`~lightsq.geometry.voxelparts.surface_offsets` of the shape; without it ``h_s`` is 0.
    interior : (X, Y, Z) bool, optional
        The whole shape, when the part is a piece of it (see :func:`concavity_terms`).

    Returns
    -------
    float
        A length in normalized units; 0 for a digitised convex body and for degenerate
        (tiny, linear, non-axis-coplanar) parts.
    """
    return concavity_terms(part, voxel=voxel, surface=surface,
                           interior=interior).value(k)


class PartHull:
    """Two-phase concavity of one cropped part: the hull count now, ``h`` and ``h_s`` on
    demand.

    The volume term needs only the hull; the distance terms (the costly queries) are
    computed by :meth:`terms` when first asked, so a search can rank cuts by the lower
    bound ``k R_v`` and compute ``h`` and ``h_s`` only for the cuts it keeps.

    Parameters
    ----------
    mask : (x, y, z) bool
        The part, cropped to its bounding box.
    voxel : float
        Voxel edge in normalized units.
    surface : (X, Y, Z, 3) float, optional
        :func:`~lightsq.geometry.voxelparts.surface_offsets` of the shape's grid; enables the surface term ``h_s``.
    lo : (3,) int
        First voxel of the part's box in that grid.
    interior : (X, Y, Z) bool, optional
        The whole shape, when the part is a piece of it: ``h_s`` does not measure near
        the part's :func:`~lightsq.geometry.voxelparts.cut_faces`.
    """

    def __init__(self, mask: np.ndarray, voxel: float, surface: np.ndarray | None = None, *,
                 lo=(0, 0, 0), interior: np.ndarray | None = None):
        self.voxel = voxel
        self.n = n = int(mask.sum())
        self.n_hull, self._mask, self._deficit = n, None, None
        self._terms: ConcavityTerms | None = None
        self._surface = None
        flat = [ax for ax in range(3) if mask.shape[ax] == 1]
        if n < 4 or len(flat) >= 2:      # tiny, or a straight line of voxels: convex
            return
        part, scale = mask, 1
        if flat:                          # one voxel thick: extrude to two layers
            mask = np.concatenate([mask, mask], axis=flat[0])
            scale = 2
        hull = _hull_mask(mask)
        if hull is None:
            return
        if surface is not None:
            self._surface = (part, surface[box_slices(lo, part.shape)], lo, interior)
        hull |= mask                      # guards against round-off at hull vertices
        deficit = hull & ~mask
        self.n_hull = int(hull.sum()) // scale
        if deficit.any():
            self._mask, self._deficit = mask, deficit

    @property
    def n_deficit(self) -> int:
        """Hull lattice points that are not part voxels."""
        return self.n_hull - self.n

    @property
    def rv(self) -> float:
        """``R_v = cbrt(3 (n_hull - n) V^3 / (4 pi))``."""
        return float(np.cbrt(3.0 * self.n_deficit * self.voxel ** 3 / (4.0 * np.pi)))

    def lower_bound(self, k: float = _K_RV) -> float:
        """``k R_v``, a lower bound of the concavity that needs no distance query."""
        return k * self.rv

    def terms(self) -> ConcavityTerms:
        """All terms, computing ``h`` and ``h_s`` on first call."""
        if self._terms is None:
            h = hs = 0.0
            if self._deficit is not None:
                h = _max_distance(self._mask, self._deficit) * self.voxel
            if self._surface is not None:
                part, offsets, lo, interior = self._surface
                cut = None if interior is None else cut_faces(lo, part, interior)
                hs = _surface_depth(part, offsets, cut) * self.voxel
            ratio = self.n_deficit / self.n_hull if self.n_hull else 0.0
            self._terms = ConcavityTerms(self.n, self.n_hull, h, self.rv, ratio, hs)
            self._mask = self._deficit = self._surface = None
        return self._terms


def _max_distance(mask: np.ndarray, deficit: np.ndarray) -> float:
    """Largest distance (voxels) from a deficit point to the part: exact, from the
    Euclidean distance transform of the part's box (:mod:`lightsq.geometry.edt`; on a
    243k-voxel box 3.5 times faster than a k-d tree query of a deficit sub-lattice,
    which was only nearly exact)."""
    return math.sqrt(edt.squared_edt(mask)[deficit].max())
