"""Signed distance of a triangle mesh on the grid (§3.1, Eq. 1-2).

Exact distances are computed only in a band of voxels around the surface; beyond it
raster sweeps carry the band's closest surface points outwards, each voxel taking a
neighbour's closest point when that one is closer (closest-point propagation). Beyond the
band the distance is an upper bound, within ~1.5 voxels of the exact one at worst and a
few hundredths of a voxel on average, so any truncation to the band is exact; it costs a
few sweeps over the grid instead of 10^6 queries against the triangles, of which those deep inside a
round shape are the slowest (every triangle is nearly equally far). The band is found
without any query: the surface is sampled densely enough that every point of it is
within half a voxel of a sample, and the sampled voxels are dilated.

Inside/outside is decided in the band, then carried to the voxels beyond: a connected
region of them that the surface does not cross (nor a hole a few voxels across: the
regions are those beyond a thicker, sealing band) takes the side most of the band voxels
its closest points came from are on; where they disagree (the region leaks through a
larger hole) each voxel takes the side of its own. The tests (:mod:`lightsq.geometry.meshsign`):

* ``"winding"``: the side of the closest point by its angle-weighted pseudonormal (free
  once the closest point is known, exact on a closed surface), on faces oriented
  coherently and outwards, and the generalized winding number (``w > 1/2``) where that
  side is undefined -- a closest point on a hole's rim, a crack, an unwelded seam. A
  hole changes the answer only near the hole.
* ``"rays"``: a majority vote of ray-parity tests along ``sign_rays`` random directions
  (Open3D); needs no consistent orientation, but a ray through a hole flips its vote.
* ``"auto"`` (default): ``"winding"``, unless the winding number is negative (below
  -1/4) on more than ``AMBIGUOUS_SHARE`` of a probe of the first points, which no
  coherently oriented surface gives, holes or not: the faces could not be oriented (a
  triangle soup), and the ray vote decides.

Whichever test decided, no voxel beyond the surface's convex hull (bounded by its extents
along 13 directions) stays inside (:func:`clip_to_extents`).
"""

from __future__ import annotations

import math

import numpy as np
import open3d as o3d
from numba import njit
from scipy import ndimage

from ..progress import report
from . import meshsign
from .grid import Grid

_CHUNK = 1 << 16  # points per closest-point query (and progress report)


def normalization(vertices: np.ndarray, grid: Grid, margin_voxels: float):
    """Centre and scale mapping the mesh into the grid: ``p = (x - center) / scale``.

    The bounding box is centred and its longest half-extent becomes
    ``1 - margin_voxels * V``, leaving an exterior band around the surface.
    """
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    center = (lo + hi) / 2.0
    half = float(np.max(hi - lo)) / 2.0
    target = 1.0 - margin_voxels * grid.voxel
    return center, half / target


SIGN_METHODS = ("auto", "winding", "rays")
#: ``sign="auto"`` falls back to the ray vote when more of the points than this have a
#: winding number below -1/4 (none on closed or holed meshes, open scans and overlapping
#: shells, where it is 0, 1 or 2 away from holes; ~10 % on an unorientable soup).
AMBIGUOUS_SHARE = 0.02
#: ``sign="auto"`` judges the winding number on at most this many of the first points.
_PROBE = 4096


class MeshSDF:
    """Signed distance of a triangle mesh at arbitrary points (negative inside).

    Parameters
    ----------
    vertices : (n, 3) float
    faces : (m, 3) int
    sign : {"auto", "winding", "rays"}
        Inside test (see the module docstring); ``"auto"`` decides on the first query and
        keeps that choice in :attr:`sign_used`.
    sign_rays : int
        Rays per point for the ray vote (odd).
    """

    def __init__(self, vertices: np.ndarray, faces: np.ndarray, sign: str = "auto",
                 sign_rays: int = 3, seed: int = 0):
        if sign not in SIGN_METHODS:
            raise ValueError(f"sign must be one of {SIGN_METHODS}, not {sign!r}")
        o3d.utility.random.seed(int(seed))
        self.sign = sign
        self.sign_used = None if sign == "auto" else sign
        self.ambiguous = 0.0
        self.sign_rays = int(sign_rays)
        self.vertices = np.ascontiguousarray(vertices, dtype=np.float64)
        self.faces = np.ascontiguousarray(faces, dtype=np.int64)
        self.scene = o3d.t.geometry.RaycastingScene()
        self.scene.add_triangles(self.vertices.astype(np.float32), self.faces.astype(np.uint32))
        self._oriented = None
        self._normals = None
        self._closed = False

    def query(self, points: np.ndarray):
        """``(n, 3)`` points -> closest points ``(n, 3)`` and inside ``(n,)`` bool."""
        points = np.asarray(points, dtype=np.float64)
        hit = self.scene.compute_closest_points(
            o3d.core.Tensor(np.ascontiguousarray(points, dtype=np.float32)))
        closest = hit["points"].numpy().astype(np.float64)
        if self.sign_used is None or self.sign_used == "winding":
            self._orient()
        if self.sign_used is None and self._closed:
            # a closed, coherent surface has no negative winding (unless it cuts itself,
            # which the probe would have sent to the ray vote past AMBIGUOUS_SHARE)
            self.sign_used = "winding"
        if self.sign_used is None:
            probe = points[:: max(1, len(points) // _PROBE)]
            w = meshsign.winding_number(self.vertices, self._oriented, probe)
            self.ambiguous = float(np.mean(w < -0.25)) if len(w) else 0.0
            self.sign_used = "winding" if self.ambiguous <= AMBIGUOUS_SHARE else "rays"
        if self.sign_used == "rays":
            occ = self.scene.compute_occupancy(
                o3d.core.Tensor(np.ascontiguousarray(points, dtype=np.float32)),
                nsamples=self.sign_rays).numpy()
            return closest, occ > 0.5
        inside, defined = self._normals.side(points, closest,
                                             hit["primitive_ids"].numpy().astype(np.int64),
                                             hit["primitive_uvs"].numpy().astype(np.float64))
        if not defined.all():
            w = meshsign.winding_number(self.vertices, self._oriented, points[~defined])
            inside[~defined] = w > 0.5
        return closest, inside

    @property
    def oriented_faces(self) -> np.ndarray:
        """The faces oriented coherently and outwards (:func:`meshsign.oriented_outward`)."""
        self._orient()
        return self._oriented

    def _orient(self):
        if self._oriented is None:
            shells = meshsign.closed_shells(self.faces)
            self._closed = shells is not None
            self._oriented = (meshsign.outward_by_volume(self.vertices, self.faces, shells)
                              if self._closed else meshsign.oriented_outward(self.vertices, self.faces))
            self._normals = meshsign.Pseudonormals(self.vertices, self._oriented)

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """``(n, 3)`` points -> ``(n,)`` float32 signed distances."""
        points = np.asarray(points, dtype=np.float64)
        closest, inside = self.query(points)
        dist = np.linalg.norm(points - closest, axis=1)
        return np.where(inside, -dist, dist).astype(np.float32)


@njit(cache=True)
def surface_voxels(vertices, faces, spacing, voxel, resolution):
    """``(r, r, r)`` bool: voxels of the grid holding a point of the triangles, found by
    sampling each triangle no coarser than ``spacing``.

    A triangle with vertex ``A`` opposite its shortest edge ``BC`` is swept as
    ``A + s ((B - A) + u (C - B))``, ``s, u`` in ``[0, 1]``: steps in ``s`` move a point by
    at most the longest edge, steps in ``u`` by at most ``|BC|``, so ``ceil(longest /
    spacing) x ceil(|BC| / spacing)`` samples keep every surface point within ``spacing``
    of one, and a sliver costs a line of samples, not a square.
    """
    band = np.zeros((resolution, resolution, resolution), np.bool_)
    for f in range(faces.shape[0]):
        p = vertices[faces[f, 0]]
        q = vertices[faces[f, 1]]
        r = vertices[faces[f, 2]]
        lqr = np.sqrt(np.sum((q - r) ** 2))
        lpr = np.sqrt(np.sum((p - r) ** 2))
        lpq = np.sqrt(np.sum((p - q) ** 2))
        if lqr <= lpr and lqr <= lpq:
            a, b, c, short = p, q, r, lqr
        elif lpr <= lpq:
            a, b, c, short = q, r, p, lpr
        else:
            a, b, c, short = r, p, q, lpq
        ns = max(int(np.ceil(max(lqr, lpr, lpq) / spacing)), 1)
        nu = max(int(np.ceil(short / spacing)), 1)
        for i in range(ns + 1):
            s = i / ns
            for j in range(nu + 1):
                u = j / nu
                x = a[0] + s * ((b[0] - a[0]) + u * (c[0] - b[0]))
                y = a[1] + s * ((b[1] - a[1]) + u * (c[1] - b[1]))
                z = a[2] + s * ((b[2] - a[2]) + u * (c[2] - b[2]))
                ix = int(np.floor((x + 1.0) / voxel))
                iy = int(np.floor((y + 1.0) / voxel))
                iz = int(np.floor((z + 1.0) / voxel))
                if 0 <= ix < resolution and 0 <= iy < resolution and 0 <= iz < resolution:
                    band[ix, iy, iz] = True
    return band


def surface_band(vertices: np.ndarray, faces: np.ndarray, grid: Grid, width: int,
                 seal: int = 0):
    """Voxels that may lie within ``width`` voxels of the surface, and the sampled voxels
    dilated by a ``(2 s + 1)^3`` cube, ``s = max(seal, width + 1)``: ``(band, sealed)``,
    ``(r, r, r)`` bool each. The cube holds the band, whose offsets reach ``width + 1``.

    Every surface point is within ``V / 2`` of a sample (:func:`surface_voxels`), and the
    sample lies in its voxel's cube, so a voxel centre within ``width`` of the surface is
    within ``width + 1/2`` of the cube of a sampled voxel. The centre at integer offset
    ``o`` from a cube is ``sqrt(sum max(0, |o_k| - 1/2)^2)`` voxels from it: the band is
    the sampled voxels dilated by the offsets where that is at most ``width + 1/2`` (123
    offsets for ``width = 2``, against the 343 of a ``7^3`` cube that also covers them).
    """
    hit = surface_voxels(np.ascontiguousarray(vertices, dtype=np.float64),
                         np.ascontiguousarray(faces, dtype=np.int64), 0.5 * grid.voxel,
                         grid.voxel, grid.resolution)
    r = max(width + 1, seal)
    o = np.arange(-r, r + 1)
    off = np.stack(np.meshgrid(o, o, o, indexing="ij"), axis=-1).reshape(-1, 3)
    near = np.sum(np.maximum(np.abs(off) - 0.5, 0.0) ** 2, axis=1) <= (width + 0.5) ** 2
    return _stamp(hit, np.ascontiguousarray(off, dtype=np.int64), near)


@njit(cache=True)
def _stamp(hit, offsets, first):
    """``hit`` dilated by the integer ``offsets (k, 3)`` flagged in ``first``, and by all of
    them (two structuring elements in one pass), bool each."""
    X, Y, Z = hit.shape
    a_out = np.zeros(hit.shape, np.bool_)
    b_out = np.zeros(hit.shape, np.bool_)
    for i in range(X):
        for j in range(Y):
            for k in range(Z):
                if not hit[i, j, k]:
                    continue
                for n in range(offsets.shape[0]):
                    a, b, c = i + offsets[n, 0], j + offsets[n, 1], k + offsets[n, 2]
                    if 0 <= a < X and 0 <= b < Y and 0 <= c < Z:
                        if first[n]:
                            a_out[a, b, c] = True
                        b_out[a, b, c] = True
    return a_out, b_out


def signed_distance(vertices: np.ndarray, faces: np.ndarray, grid: Grid, sign: str = "auto",
                    band: int = 2, sign_rays: int = 3, seed: int = 0, passes: int = 2,
                    seal: int = 3):
    """Full SDF of a mesh (already in the normalized frame) at the voxel centres.

    Parameters
    ----------
    vertices : (n, 3) float
    faces : (m, 3) int
    grid : Grid
    sign : {"auto", "winding", "rays"}
        Inside test in the band (module docstring).
    band : int
        Voxels within this many voxels of the surface get exact distances; beyond, the
        propagated ones are within a few hundredths of a voxel on average.
    sign_rays : int
        Rays per voxel for ``sign="rays"``.
    passes : int
        At most this many forward and backward sweep pairs of the closest-point
        propagation beyond the band (:func:`_propagate`); at least one runs, which
        reaches every voxel.
    seal : int
        The regions that vote on their side are those beyond the sampled voxels dilated
        by a ``(2 seal + 1)^3`` cube (``seal`` at least ``band + 1``, so that the cube
        holds the band): it closes holes up to ~``2 seal`` voxels across, so
        the region inside a holed surface stays apart from the outside (with the band
        alone, 2,740 voxels of a holed development mesh took the wrong side, against 160).
        Voxels between the band and that cube take the side their closest point came from.

    Returns
    -------
    sdf : (r, r, r) float32, negative inside
    sign_used : str
        ``"winding"`` or ``"rays"``: the test that decided (``sign="auto"`` chooses).
    """
    sdf_at = MeshSDF(vertices, faces, sign, sign_rays, seed)
    near, sealed = surface_band(sdf_at.vertices, sdf_at.faces, grid, band, seal)
    if not near.any():
        raise ValueError("signed_distance: no face of the mesh lies inside the grid")
    idx = np.argwhere(near)
    cps = np.zeros(grid.shape + (3,))
    inside = np.zeros(grid.shape, dtype=bool)
    pts = grid.point_of(idx)
    closest, side = np.zeros_like(pts), np.zeros(len(pts), bool)
    for i in range(0, len(pts), _CHUNK):
        closest[i:i + _CHUNK], side[i:i + _CHUNK] = sdf_at.query(pts[i:i + _CHUNK])
        report("distance queries", min(i + _CHUNK, len(pts)), len(pts))
    cps[near], inside[near] = closest, side
    if not near.all():
        far = ~near
        source = _propagate(cps, inside, near, grid.voxel, max(int(passes), 1))
        inside[far] = source[far]
        beyond = ~sealed
        inside[beyond] = _far_side(beyond, source[beyond])
    if sdf_at.sign_used == "winding":
        _settle_cavities(inside, sdf_at, grid)
    clip_to_extents(inside, sdf_at.vertices, grid)
    return _signed(cps, inside, grid.voxel), sdf_at.sign_used


#: The cube's 3 axes, 6 face diagonals and 4 body diagonals: a surface's extents along
#: them bound the 26-sided polytope (a 26-DOP) that holds its convex hull.
_EXTENT_DIRECTIONS = np.array([(1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 0), (1, -1, 0), (1, 0, 1),
                               (1, 0, -1), (0, 1, 1), (0, 1, -1), (1, 1, 1), (1, 1, -1),
                               (1, -1, 1), (-1, 1, 1)], float)


def clip_to_extents(inside: np.ndarray, vertices: np.ndarray, grid: Grid) -> int:
    """Turn outside every inside voxel whose centre lies beyond the surface's extents along
    :data:`_EXTENT_DIRECTIONS` (in place); returns how many.

    Whatever the test, a point outside a surface's convex hull is outside the surface: a
    closed surface's interior lies in its hull, and from beyond the hull an open one spans
    less than a half-space's solid angle (generalized winding number below 1/2). Far
    regions can still come out inside: the ray-parity vote of a triangle soup (on a
    development chair that cannot be oriented, half of its "inside" voxels lay outside its
    hull, filling grid corners the fill then covered), a leaky region whose voxels keep
    their band sources' side. The polytope is a superset of the hull, so this moves no
    voxel that a correct test would put inside; it is one projection per direction of the
    inside voxels only.
    """
    idx = np.argwhere(inside)
    pts = grid.point_of(idx)
    eps = 1e-6 * grid.voxel
    beyond = np.zeros(len(idx), bool)
    for d in _EXTENT_DIRECTIONS / np.linalg.norm(_EXTENT_DIRECTIONS, axis=1, keepdims=True):
        extent = vertices @ d
        along = pts @ d
        beyond |= (along < extent.min() - eps) | (along > extent.max() + eps)
    inside[tuple(idx[beyond].T)] = False
    return int(beyond.sum())


def _settle_cavities(inside: np.ndarray, sdf_at: "MeshSDF", grid: Grid) -> None:
    """Give enclosed outside voxels the winding number's side (in place).

    The pseudonormal test is exact for the true closest point of a clean closed surface,
    but where two sheets nearly touch (a slit-thin groove, a marching-cubed crease) the
    closest point a float32 query returns can sit on the wrong sheet, and a voxel a few
    voxels deep comes out outside: measured on a marching-cubed L-bracket, pairs of voxels
    3.4 V inside, which the convex split then reads as a cavity and cuts around. Real
    cavities are rare and small, so every outside region not connected to the grid's
    border is checked by the generalized winding number, which is robust there, and
    takes its side (``w > 1/2``) voxel by voxel.
    """
    labels, n = ndimage.label(~inside)
    if n <= 1:
        return
    border = np.unique(np.concatenate([labels[[0, -1]].ravel(), labels[:, [0, -1]].ravel(),
                                       labels[:, :, [0, -1]].ravel()]))
    enclosed = np.ones(n + 1, bool)
    enclosed[border] = False
    enclosed[0] = False
    idx = np.argwhere(enclosed[labels])
    if len(idx):
        w = meshsign.winding_number(sdf_at.vertices, sdf_at.oriented_faces, grid.point_of(idx))
        inside[tuple(idx[w > 0.5].T)] = True


#: Neighbour offsets that precede a voxel in C order (the forward sweep's); the backward
#: sweep takes their negatives.
_BEFORE = np.array([(a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1)
                    if (a, b, c) < (0, 0, 0)], dtype=np.int64)


def _propagate(cps, inside, near, voxel, passes):
    """Closest points of the voxels beyond the band, and the side each one came from.

    Raster sweeps of closest-point propagation (after Danielsson's vector distance
    transform): a forward sweep in C order lets each voxel beyond the band take a
    preceding 26-neighbour's surface point when that one is closer than its own, a
    backward sweep the following neighbours'; ``passes`` pairs of sweeps at most, fewer
    when one changes nothing (on a sphere at 40^3, one pair leaves the far distances 0.016
    voxels long on average, two 0.009, four the same; a distance transform to the nearest
    band voxel and four 6-neighbour sweeps left 0.011). Every point taken is a real surface point, so the distance
    is an upper bound of the exact one, and within a few hundredths of a voxel of it on
    average. Fills ``cps (r, r, r, 3)`` beyond ``near`` in place; returns, per voxel,
    the side (``inside``) of the band voxel whose closest point it took.
    """
    source = inside.copy()
    _sweeps(cps, source, np.ascontiguousarray(near), voxel, passes, _BEFORE)
    return source


@njit(cache=True)
def _sweeps(cps, source, near, voxel, passes, before):
    X, Y, Z = near.shape
    best = np.full(near.shape, np.inf)
    for i in range(X):
        for j in range(Y):
            for k in range(Z):
                if near[i, j, k]:
                    best[i, j, k] = 0.0   # a band voxel keeps its exact closest point
    n = before.shape[0]
    for _ in range(passes):
        changed = False
        for sweep in range(2):
            sgn = 1 if sweep == 0 else -1   # forward: the preceding neighbours
            for ii in range(X):
                i = ii if sweep == 0 else X - 1 - ii
                x = -1.0 + voxel * (i + 0.5)
                for jj in range(Y):
                    j = jj if sweep == 0 else Y - 1 - jj
                    y = -1.0 + voxel * (j + 0.5)
                    for kk in range(Z):
                        k = kk if sweep == 0 else Z - 1 - kk
                        if near[i, j, k]:
                            continue
                        z = -1.0 + voxel * (k + 0.5)
                        d = best[i, j, k]
                        for m in range(n):
                            a = i + sgn * before[m, 0]
                            b = j + sgn * before[m, 1]
                            c = k + sgn * before[m, 2]
                            if a < 0 or a >= X or b < 0 or b >= Y or c < 0 or c >= Z:
                                continue
                            if best[a, b, c] == np.inf:
                                continue
                            e = ((x - cps[a, b, c, 0]) ** 2 + (y - cps[a, b, c, 1]) ** 2
                                 + (z - cps[a, b, c, 2]) ** 2)
                            if e < d:
                                d = e
                                cps[i, j, k, 0] = cps[a, b, c, 0]
                                cps[i, j, k, 1] = cps[a, b, c, 1]
                                cps[i, j, k, 2] = cps[a, b, c, 2]
                                source[i, j, k] = source[a, b, c]
                                changed = True
                        best[i, j, k] = d
        if not changed:
            break


@njit(cache=True)
def _signed(cps, inside, voxel):
    """``(r, r, r)`` float32: the distance of each voxel centre to its closest point,
    negative inside."""
    X, Y, Z = inside.shape
    out = np.empty((X, Y, Z), np.float32)
    for i in range(X):
        x = -1.0 + voxel * (i + 0.5)
        for j in range(Y):
            y = -1.0 + voxel * (j + 0.5)
            for k in range(Z):
                z = -1.0 + voxel * (k + 0.5)
                d = math.sqrt((x - cps[i, j, k, 0]) ** 2 + (y - cps[i, j, k, 1]) ** 2
                              + (z - cps[i, j, k, 2]) ** 2)
                out[i, j, k] = -d if inside[i, j, k] else d
    return out


def _far_side(far: np.ndarray, source: np.ndarray, decisive: float = 0.9) -> np.ndarray:
    """Side of each far voxel from the side ``source`` of the band voxel its closest
    point came from.

    A far region the surface encloses takes its majority side (a stray band vote cannot
    poke a spike into it); a region whose sources disagree by more than ``1 - decisive``
    leaks through a hole, and each voxel keeps its source's side.
    """
    labels, n = ndimage.label(far)
    lab = labels[far]
    share = (np.bincount(lab, weights=source, minlength=n + 1)
             / np.maximum(np.bincount(lab, minlength=n + 1), 1))[lab]
    return np.where(share >= decisive, True, np.where(share <= 1 - decisive, False, source))
