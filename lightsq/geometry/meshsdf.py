"""Signed distance of a triangle mesh on the grid (§3.1, Eq. 1-2).

Exact distances are computed only in a band of voxels around the surface; beyond it the
distance is that to the closest surface point of the nearest band voxel (a Euclidean
feature transform), improved by a few sweeps in which each voxel takes a neighbour's
closest point when that one is closer (closest-point propagation). Beyond the band the
distance is an upper bound, within ~1.5 voxels of the exact one at worst and 0.01 voxel
on average on real meshes, so any truncation to the band is exact; it costs a distance
transform instead of 10^6 queries against the triangles, of which those deep inside a
round shape are the slowest (every triangle is nearly equally far). The band is found
without any query: the surface is sampled densely enough that every point of it is
within half a voxel of a sample, and the sampled voxels are dilated.

Inside/outside is decided in the band, then carried to the voxels beyond: a connected
region of them that the surface does not cross takes the side most of its nearest band
voxels are on; where they disagree (the region leaks through a hole in the surface) each
voxel takes its nearest band voxel's side. The tests (:mod:`lightsq.geometry.meshsign`):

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
"""

from __future__ import annotations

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


def surface_band(vertices: np.ndarray, faces: np.ndarray, grid: Grid, width: int) -> np.ndarray:
    """Voxels that may lie within ``width`` voxels of the surface, ``(r, r, r)`` bool.

    Every surface point is within ``V / 2`` of a sample (:func:`surface_voxels`), so in
    a sampled voxel or a neighbour of one; dilating the sampled voxels by ``width + 1``
    (a cube) then covers every voxel centre closer than ``width`` voxels to the surface.
    """
    hit = surface_voxels(np.ascontiguousarray(vertices, dtype=np.float64),
                         np.ascontiguousarray(faces, dtype=np.int64), 0.5 * grid.voxel,
                         grid.voxel, grid.resolution)
    return ndimage.binary_dilation(hit, np.ones((3, 3, 3), bool), iterations=width + 1)


def signed_distance(vertices: np.ndarray, faces: np.ndarray, grid: Grid, sign: str = "auto",
                    band: int = 2, sign_rays: int = 3, seed: int = 0, passes: int = 4):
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
        Neighbour passes of the closest-point propagation beyond the band.

    Returns
    -------
    sdf : (r, r, r) float32, negative inside
    sign_used : str
        ``"winding"`` or ``"rays"``: the test that decided (``sign="auto"`` chooses).
    """
    sdf_at = MeshSDF(vertices, faces, sign, sign_rays, seed)
    near = surface_band(sdf_at.vertices, sdf_at.faces, grid, band)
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
        nearest = _nearest_of(far)
        inside[far] = _far_side(far, inside[nearest])
        cps[far] = cps[nearest]
        _refine_far(cps, far, grid.voxel, passes)
    if sdf_at.sign_used == "winding":
        _settle_cavities(inside, sdf_at, grid)
    dist = np.linalg.norm(grid.centers().reshape(grid.shape + (3,)) - cps, axis=3)
    return np.where(inside, -dist, dist).astype(np.float32), sdf_at.sign_used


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


@njit(cache=True)
def _refine_far(cps, far, voxel, passes):
    """Closest-point propagation: each far voxel takes the closest of its own and its six
    neighbours' surface points, ``passes`` sweeps (in place on ``cps (r, r, r, 3)``).

    The nearest band voxel's closest point is not always the voxel's own (across a
    medial axis, around a bend); a neighbour's is a real surface point too, so the
    distance only falls, and stays an upper bound of the exact one.
    """
    X, Y, Z = far.shape
    for _ in range(passes):
        for i in range(X):
            x = -1.0 + voxel * (i + 0.5)
            for j in range(Y):
                y = -1.0 + voxel * (j + 0.5)
                for k in range(Z):
                    if not far[i, j, k]:
                        continue
                    z = -1.0 + voxel * (k + 0.5)
                    best = ((x - cps[i, j, k, 0]) ** 2 + (y - cps[i, j, k, 1]) ** 2
                            + (z - cps[i, j, k, 2]) ** 2)
                    for n in range(6):
                        a, b, c = i, j, k
                        if n == 0:
                            a -= 1
                        elif n == 1:
                            a += 1
                        elif n == 2:
                            b -= 1
                        elif n == 3:
                            b += 1
                        elif n == 4:
                            c -= 1
                        else:
                            c += 1
                        if a < 0 or a >= X or b < 0 or b >= Y or c < 0 or c >= Z:
                            continue
                        d = ((x - cps[a, b, c, 0]) ** 2 + (y - cps[a, b, c, 1]) ** 2
                             + (z - cps[a, b, c, 2]) ** 2)
                        if d < best:
                            best = d
                            cps[i, j, k, 0] = cps[a, b, c, 0]
                            cps[i, j, k, 1] = cps[a, b, c, 1]
                            cps[i, j, k, 2] = cps[a, b, c, 2]


def _nearest_of(far: np.ndarray) -> tuple:
    """Index arrays of the nearest voxel outside ``far`` for each voxel of ``far``."""
    nearest = ndimage.distance_transform_edt(far, return_distances=False, return_indices=True)
    return tuple(nearest[d][far] for d in range(3))


def _far_side(far: np.ndarray, nearest_inside: np.ndarray, decisive: float = 0.9) -> np.ndarray:
    """Side of each far voxel from its nearest band voxel's side ``nearest_inside``.

    A far region the surface encloses takes its majority side (a stray band vote cannot
    poke a spike into it); a region whose nearest band voxels disagree by more than
    ``1 - decisive`` leaks through a hole, and each voxel keeps its nearest band voxel's
    side.
    """
    labels, n = ndimage.label(far)
    lab = labels[far]
    share = (np.bincount(lab, weights=nearest_inside, minlength=n + 1)
             / np.maximum(np.bincount(lab, minlength=n + 1), 1))[lab]
    return np.where(share >= decisive, True, np.where(share <= 1 - decisive, False, nearest_inside))
