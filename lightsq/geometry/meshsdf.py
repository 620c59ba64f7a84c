"""Signed distance of a triangle mesh on the grid (§3.1, Eq. 1-2).

Exact distances are computed only in a band of voxels around the surface; beyond it the
distance is that to the closest surface point of the nearest band voxel (closest-point
propagation through a Euclidean feature transform), which is exact to within a fraction
of a voxel there and costs a distance transform instead of 10^6 queries against the
triangles. The band is found without any query: the surface is sampled densely enough
that every voxel it passes through holds a sample, and those voxels are dilated.

Inside/outside is decided in the band only, then carried to the voxels outside it: a
connected region of them that the surface does not cross takes the side most of its
nearest band voxels are on; where they disagree (the region leaks through a hole in the
surface) each voxel takes its nearest band voxel's side. The tests for the band:

* ``"winding"``: the generalized winding number (libigl's fast winding number) of the
  mesh with its faces oriented coherently and outwards, ``w > 1/2`` inside. It degrades
  gracefully where the surface has holes, cracks or unwelded seams: a hole changes ``w``
  only near the hole.
* ``"rays"``: a majority vote of ray-parity tests along ``sign_rays`` random directions
  (Open3D); needs no consistent orientation, but a ray through a hole flips its vote.
* ``"auto"`` (default): the winding number, unless it is negative (below -1/4) on more
  than ``AMBIGUOUS_SHARE`` of the band, which no coherently oriented surface gives, holes
  or not: the faces could not be oriented (a triangle soup), and the ray vote decides.
"""

from __future__ import annotations

import numpy as np
import open3d as o3d
from scipy import ndimage

from ..progress import chunked
from .grid import Grid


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
#: ``sign="auto"`` falls back to the ray vote when more of the band than this has a
#: winding number below -1/4 (none on closed or holed meshes, open scans and overlapping
#: shells, where it is 0, 1 or 2 away from holes; ~10 % on an unorientable soup).
AMBIGUOUS_SHARE = 0.02


class MeshSDF:
    """Signed distance of a triangle mesh at arbitrary points (negative inside).

    Parameters
    ----------
    vertices : (n, 3) float
    faces : (m, 3) int
    sign : {"auto", "winding", "rays"}
        Inside test (see the module docstring); ``"auto"`` decides on the first call of
        :meth:`inside` and keeps that choice in :attr:`sign_used`.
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

    def closest(self, points: np.ndarray) -> np.ndarray:
        """``(n, 3)`` points -> ``(n, 3)`` closest points on the triangles."""
        pts = o3d.core.Tensor(np.ascontiguousarray(points, dtype=np.float32))
        return self.scene.compute_closest_points(pts)["points"].numpy().astype(np.float64)

    def inside(self, points: np.ndarray) -> np.ndarray:
        """``(n,)`` bool: the points inside the mesh, by the configured test."""
        points = np.asarray(points, dtype=np.float64)
        if self.sign_used != "rays":
            if self._oriented is None:
                self._oriented = oriented_outward(self.vertices, self.faces)
            w = winding_number(self.vertices, self._oriented, points)
            if self.sign_used is None:
                self.ambiguous = float(np.mean(w < -0.25))
                self.sign_used = "winding" if self.ambiguous <= AMBIGUOUS_SHARE else "rays"
            if self.sign_used == "winding":
                return w > 0.5
        pts = o3d.core.Tensor(np.ascontiguousarray(points, dtype=np.float32))
        return self.scene.compute_occupancy(pts, nsamples=self.sign_rays).numpy() > 0.5

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """``(n, 3)`` points -> ``(n,)`` float32 signed distances."""
        points = np.asarray(points, dtype=np.float64)
        dist = np.linalg.norm(points - self.closest(points), axis=1)
        return np.where(self.inside(points), -dist, dist).astype(np.float32)


def oriented_outward(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Faces turned so that each edge-connected patch is coherent and faces outwards.

    Generated meshes are mostly oriented already; exported and merged assets often have
    patches flipped, which would cancel their winding numbers.
    """
    import igl  # deferred: only the winding-number sign needs it

    faces = np.ascontiguousarray(faces, dtype=np.int64)
    coherent, patch = igl.bfs_orient(faces)[:2]
    out = igl.orient_outward(np.ascontiguousarray(vertices, dtype=np.float64),
                             np.ascontiguousarray(coherent, dtype=np.int64),
                             np.ascontiguousarray(patch, dtype=np.int64).reshape(-1, 1))[0]
    return np.ascontiguousarray(out, dtype=np.int64)


def winding_number(vertices: np.ndarray, faces: np.ndarray, points: np.ndarray,
                   max_edge: float = 0.04) -> np.ndarray:
    """Generalized winding number of a triangle mesh at ``(n, 3)`` points, ``(n,)``.

    About 1 inside and 0 outside a closed, outward-oriented mesh; near a hole it falls
    smoothly between the two. Barnes-Hut approximation (libigl), exact near the surface.
    Triangles longer than ``max_edge`` are split first (solid angles add up, so the value
    is the same): the approximation only pays off for triangles small beside their
    distance, and a CAD part's long triangles made it ~30x slower.
    """
    import igl  # deferred: only the winding-number sign needs it

    vertices, faces = split_long_edges(np.asarray(vertices, dtype=np.float64), faces, max_edge)
    return np.asarray(igl.fast_winding_number(
        np.ascontiguousarray(vertices, dtype=np.float64),
        np.ascontiguousarray(faces, dtype=np.int64),
        np.ascontiguousarray(points, dtype=np.float64)), dtype=np.float64)


def split_long_edges(vertices: np.ndarray, faces: np.ndarray, max_edge: float):
    """Split every triangle into four at its edge midpoints until no edge exceeds
    ``max_edge``.

    The result has T-junctions (neighbours are split independently): it is meant for
    sums over triangles such as the winding number, not as a mesh.

    Returns
    -------
    vertices : (n', 3) float64
    faces : (m', 3) int64
    """
    done, todo = [], np.asarray(faces, dtype=np.int64)
    verts = [np.asarray(vertices, dtype=np.float64)]
    n = len(verts[0])
    while len(todo):
        allv = np.concatenate(verts) if len(verts) > 1 else verts[0]
        verts = [allv]
        tri = allv[todo]
        longest = np.max(np.linalg.norm(tri - np.roll(tri, -1, axis=1), axis=2), axis=1)
        long = longest > max_edge
        done.append(todo[~long])
        todo, tri = todo[long], tri[long]
        if not len(todo):
            break
        mids = 0.5 * (tri + np.roll(tri, -1, axis=1))  # midpoints of edges 01, 12, 20
        m = len(todo)
        ids = n + np.arange(3 * m).reshape(m, 3)
        verts.append(mids.reshape(-1, 3))
        n += 3 * m
        a, b, c = todo[:, 0], todo[:, 1], todo[:, 2]
        ab, bc, ca = ids[:, 0], ids[:, 1], ids[:, 2]
        todo = np.concatenate([np.stack([a, ab, ca], 1), np.stack([ab, b, bc], 1),
                               np.stack([ca, bc, c], 1), np.stack([ab, bc, ca], 1)])
    return np.concatenate(verts), np.concatenate(done)


def surface_samples(vertices: np.ndarray, faces: np.ndarray, spacing: float) -> np.ndarray:
    """Points on the triangles no farther than ``spacing`` from any point of the surface.

    Each triangle is cut into ``k^2`` similar triangles, ``k = ceil(longest edge /
    spacing)``, and their corners are the samples; triangles are grouped by ``k`` so the
    work is vectorised.

    Returns
    -------
    points : (s, 3) float64
    """
    tri = vertices[faces]
    edges = np.stack([tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 1], tri[:, 0] - tri[:, 2]], 1)
    longest = np.sqrt(np.max(np.sum(edges * edges, axis=2), axis=1))
    ks = np.maximum(np.ceil(longest / spacing), 1).astype(np.int64)
    out = [vertices]
    for k in np.unique(ks[ks > 1]):
        i, j = np.meshgrid(np.arange(k + 1), np.arange(k + 1), indexing="ij")
        keep = i + j <= k
        bary = np.stack([i[keep], j[keep]], 1).astype(np.float64) / k  # (b, 2)
        t = tri[ks == k]
        out.append((t[:, None, 0] + bary[None, :, :1] * (t[:, None, 1] - t[:, None, 0])
                    + bary[None, :, 1:] * (t[:, None, 2] - t[:, None, 0])).reshape(-1, 3))
    return np.concatenate(out)


def surface_band(vertices: np.ndarray, faces: np.ndarray, grid: Grid, width: int) -> np.ndarray:
    """Voxels that may lie within ``width`` voxels of the surface, ``(r, r, r)`` bool.

    Every voxel the surface passes through holds a sample (spacing ``V / 2``); dilating
    those voxels by ``width + 1`` (a cube) then covers every voxel centre closer than
    ``width`` voxels to the surface.
    """
    V = grid.voxel
    idx = np.floor((surface_samples(vertices, faces, 0.5 * V) + 1.0) / V).astype(np.int64)
    idx = idx[np.all((idx >= 0) & (idx < grid.resolution), axis=1)]
    band = np.zeros(grid.shape, dtype=bool)
    band[idx[:, 0], idx[:, 1], idx[:, 2]] = True
    return ndimage.binary_dilation(band, np.ones((3, 3, 3), bool), iterations=width + 1)


def signed_distance(vertices: np.ndarray, faces: np.ndarray, grid: Grid, sign: str = "auto",
                    band: int = 4, sign_rays: int = 3, seed: int = 0):
    """Full SDF of a mesh (already in the normalized frame) at the voxel centres.

    Parameters
    ----------
    vertices : (n, 3) float
    faces : (m, 3) int
    grid : Grid
    sign : {"auto", "winding", "rays"}
        Inside test in the band (module docstring).
    band : int
        Voxels within this many voxels of the surface get exact distances (the fit's
        annealed truncation reaches 4 voxels by default).
    sign_rays : int
        Rays per voxel for ``sign="rays"``.

    Returns
    -------
    sdf : (r, r, r) float32, negative inside
    sign_used : str
        ``"winding"`` or ``"rays"``: the test that decided (``sign="auto"`` chooses).
    """
    sdf_at = MeshSDF(vertices, faces, sign, sign_rays, seed)
    near = surface_band(sdf_at.vertices, sdf_at.faces, grid, band)
    idx = np.argwhere(near)
    pts = grid.point_of(idx)
    cps = np.zeros(grid.shape + (3,))
    cps[near] = chunked(sdf_at.closest, pts, "distance queries")
    inside = np.zeros(grid.shape, dtype=bool)
    inside[near] = sdf_at.inside(pts)
    if near.all():
        far = np.zeros(grid.shape, dtype=bool)
    else:
        far = ~near
        # For each far voxel, the nearest band voxel: its closest point and its side.
        nearest = ndimage.distance_transform_edt(far, return_distances=False,
                                                 return_indices=True)
        nearest = tuple(nearest[d][far] for d in range(3))
        inside[far] = _far_side(far, inside[nearest])
        cps[far] = cps[nearest]
        # Depths inside size the inscribed spheres of the fill and the pruning: exact.
        deep = far & inside
        cps[deep] = chunked(sdf_at.closest, grid.point_of(np.argwhere(deep)), "depth queries")
    dist = np.linalg.norm(grid.centers().reshape(grid.shape + (3,)) - cps, axis=3)
    return np.where(inside, -dist, dist).astype(np.float32), sdf_at.sign_used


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
