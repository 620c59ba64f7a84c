"""Inside/outside of a triangle mesh: the side of the closest point, the generalized winding
number where that side is undefined, and the face orientation both rely on.

* **Closest-point side** (Baerentzen & Aanaes 2005): a point is inside a closed,
  consistently oriented mesh exactly when ``(x - c) . n < 0``, with ``c`` its closest
  point and ``n`` the angle-weighted pseudonormal of the feature ``c`` lies on (the face,
  the edge -- the sum of its two face normals -- or the vertex -- the face normals
  weighted by their angles there). It costs nothing once the closest point is known.
* **Generalized winding number** (libigl's fast winding number): about 1 inside and 0
  outside, falling smoothly between the two across a hole. It decides where the closest
  point's side is undefined: on a boundary or non-manifold edge or vertex (a hole's rim,
  a crack, an unwelded seam), for a point on the surface itself, and, on a mesh of
  several shells, wherever the closest shell says outside (overlapping shells: a point
  outside one can be inside another).

Both need faces oriented coherently and outwards: :func:`oriented_outward` turns each
edge-connected patch so; a closed, coherent surface (:func:`closed_shells`, most
generated meshes) only needs each shell's sign, from its volume (:func:`outward_by_volume`).
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components


def oriented_outward(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Faces turned so that each edge-connected patch is coherent and faces outwards.

    Generated meshes are mostly oriented already; exported and merged assets often have
    patches flipped, which would cancel their winding numbers and flip their normals.
    """
    import igl  # deferred: only the winding-number and closest-point sides need it

    faces = np.ascontiguousarray(faces, dtype=np.int64)
    coherent, patch = igl.bfs_orient(faces)[:2]
    out = igl.orient_outward(np.ascontiguousarray(vertices, dtype=np.float64),
                             np.ascontiguousarray(coherent, dtype=np.int64),
                             np.ascontiguousarray(patch, dtype=np.int64).reshape(-1, 1))[0]
    return np.ascontiguousarray(out, dtype=np.int64)


def closed_shells(faces: np.ndarray) -> np.ndarray | None:
    """The shell of each face of a closed, coherently oriented surface, or None.

    Closed and coherent: every edge joins exactly two faces that run along it in opposite
    directions (each shell then faces inwards or outwards as a whole). A shell is a set of
    faces joined through shared edges (two shells touching at a vertex stay two). One sort
    of the undirected edges answers both.

    Returns
    -------
    (m,) int or None
        Shell labels 0..k-1, or None when the surface is open, incoherent or non-manifold.
    """
    f = np.asarray(faces, dtype=np.int64)
    if len(f) == 0:
        return None
    a, b = f.ravel(), np.roll(f, -1, axis=1).ravel()
    if np.any(a == b):
        return None
    key = np.minimum(a, b) * np.int64(f.max() + 1) + np.maximum(a, b)
    order = np.argsort(key, kind="stable")
    key, forward = key[order], (a < b)[order]
    # each undirected edge exactly twice, once in each direction
    if (not np.array_equal(key[0::2], key[1::2]) or np.any(key[2::2] == key[1:-1:2])
            or np.any(forward[0::2] == forward[1::2])):
        return None
    face = np.repeat(np.arange(len(f)), 3)[order]
    graph = coo_matrix((np.ones(len(face) // 2), (face[0::2], face[1::2])), shape=(len(f),) * 2)
    return connected_components(graph, directed=False)[1]


def outward_by_volume(vertices: np.ndarray, faces: np.ndarray, shells: np.ndarray) -> np.ndarray:
    """The faces of a closed, coherent mesh with every inward shell turned.

    A closed, coherently oriented shell faces outwards exactly when its signed volume is
    positive, so this replaces :func:`oriented_outward`'s per-patch visibility test there
    (1.8 s of voxelize on a 1 M-face sphere, for the same answer). ``shells``: the faces'
    shells (:func:`closed_shells`).
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    det = np.einsum("ij,ij->i", v[f[:, 0]], np.cross(v[f[:, 1]], v[f[:, 2]]))
    inward = np.bincount(shells, weights=det) < 0
    out = f.copy()
    turn = inward[shells]
    out[turn] = out[turn][:, ::-1]
    return np.ascontiguousarray(out)


def longest_edges(vertices: np.ndarray, faces: np.ndarray, chunk: int = 1 << 18) -> np.ndarray:
    """Length of each triangle's longest edge, ``(m,)``, in blocks of ``chunk`` faces (a
    5 M-face mesh would otherwise hold several (m, 3, 3) float arrays at once)."""
    out = np.empty(len(faces))
    for start in range(0, len(faces), chunk):
        tri = vertices[faces[start:start + chunk]]
        sq = np.sum((tri - np.roll(tri, -1, axis=1)) ** 2, axis=2)
        out[start:start + chunk] = np.sqrt(sq.max(axis=1))
    return out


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
    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    long = longest_edges(vertices, faces) > max_edge
    done, todo = [faces[~long]], faces[long]
    verts, n = [vertices], len(vertices)
    while len(todo):
        tri = np.concatenate(verts)[todo] if len(verts) > 1 else verts[0][todo]
        mids = 0.5 * (tri + np.roll(tri, -1, axis=1))  # midpoints of edges 01, 12, 20
        m = len(todo)
        ab, bc, ca = (n + np.arange(3 * m).reshape(m, 3)).T
        verts.append(mids.reshape(-1, 3))
        n += 3 * m
        a, b, c = todo.T
        quads = np.concatenate([np.stack([a, ab, ca], 1), np.stack([ab, b, bc], 1),
                                np.stack([ca, bc, c], 1), np.stack([ab, bc, ca], 1)])
        allv = np.concatenate(verts)
        verts = [allv]
        long = longest_edges(allv, quads) > max_edge
        done.append(quads[~long])
        todo = quads[long]
    return np.concatenate(verts), np.concatenate(done)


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

    if len(points) == 0:
        return np.zeros(0)
    vertices, faces = split_long_edges(np.asarray(vertices, dtype=np.float64), faces, max_edge)
    return np.asarray(igl.fast_winding_number(
        np.ascontiguousarray(vertices, dtype=np.float64),
        np.ascontiguousarray(faces, dtype=np.int64),
        np.ascontiguousarray(points, dtype=np.float64)), dtype=np.float64)


class Pseudonormals:
    """Angle-weighted pseudonormals of a mesh's faces, edges and vertices.

    Parameters
    ----------
    vertices : (n, 3) float
    faces : (m, 3) int, oriented coherently and outwards (:func:`oriented_outward`)
    """

    def __init__(self, vertices: np.ndarray, faces: np.ndarray):
        v = np.asarray(vertices, dtype=np.float64)
        f = np.asarray(faces, dtype=np.int64)
        tri = v[f]
        normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        self.face = normal / np.maximum(np.linalg.norm(normal, axis=1), 1e-300)[:, None]
        # Sums by bincount, corner by corner and coordinate by coordinate: np.add.at is
        # ~10x slower, and one (3m, 3) array of weights holds 360 MB on 5 M faces.
        self.vertex = np.zeros_like(v)
        for c in range(3):
            e1 = tri[:, (c + 1) % 3] - tri[:, c]
            e2 = tri[:, (c + 2) % 3] - tri[:, c]
            cos = np.sum(e1 * e2, axis=1) / np.maximum(
                np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1), 1e-300)
            angle = np.arccos(np.clip(cos, -1, 1))
            for d in range(3):
                self.vertex[:, d] += np.bincount(f[:, c], weights=angle * self.face[:, d],
                                                 minlength=len(v))
        # Edge k of a face joins corners k and k + 1: (0, 1), (1, 2), (2, 0).
        pairs = np.sort(np.stack([f, np.roll(f, -1, axis=1)], axis=2).reshape(-1, 2), axis=1)
        keys = pairs[:, 0] * np.int64(len(v)) + pairs[:, 1]
        uniq, inverse, uses = np.unique(keys, return_inverse=True, return_counts=True)
        self.edge_of = inverse.reshape(-1, 3)
        self.edge = np.zeros((len(uniq), 3))
        for k in range(3):
            for d in range(3):
                self.edge[:, d] += np.bincount(self.edge_of[:, k], weights=self.face[:, d],
                                               minlength=len(uniq))
        self.edge_open = uses != 2
        self.vertex_open = np.zeros(len(v), bool)
        open_pairs = pairs[self.edge_open[inverse]]
        self.vertex_open[open_pairs.ravel()] = True
        self.faces = f
        # Shells apart from each other: a point outside the closest one's surface can
        # still be inside another (overlapping shells, common in generated meshes).
        graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(v), len(v)))
        used = np.unique(f)
        self.shells = len(np.unique(connected_components(graph, directed=False)[1][used]))

    def side(self, points, closest, face_ids, uvs, tol: float = 1e-5):
        """Inside by the closest point's pseudonormal, and where that answer holds.

        Parameters
        ----------
        points, closest : (k, 3) float
        face_ids : (k,) int, the face the closest point lies on
        uvs : (k, 2) float, its barycentric coordinates ``(u, v)``: ``c = (1 - u - v) A
            + u B + v C``

        Returns
        -------
        inside : (k,) bool
        defined : (k,) bool
            False on an open or non-manifold edge or vertex, or for a point on the
            surface: the side is undefined there; with several shells also False where
            the closest one says outside (another shell may hold the point).
        """
        w = np.stack([1.0 - uvs[:, 0] - uvs[:, 1], uvs[:, 0], uvs[:, 1]], axis=1)
        zero = w < tol
        nz = zero.sum(axis=1)
        normal = self.face[face_ids].copy()
        defined = np.ones(len(points), bool)
        on_edge = nz == 1
        if on_edge.any():
            # A zero weight at corner c: the point is on the edge (c + 1, c + 2).
            slot = (np.argmax(zero[on_edge], axis=1) + 1) % 3
            e = self.edge_of[face_ids[on_edge], slot]
            normal[on_edge] = self.edge[e]
            defined[on_edge] = ~self.edge_open[e]
        at_vertex = nz >= 2
        if at_vertex.any():
            corner = np.argmax(w[at_vertex], axis=1)
            vid = self.faces[face_ids[at_vertex], corner]
            normal[at_vertex] = self.vertex[vid]
            defined[at_vertex] = ~self.vertex_open[vid]
        offset = np.sum((points - closest) * normal, axis=1)
        defined &= np.abs(offset) > 1e-12
        if self.shells > 1:
            defined &= offset < 0.0
        return offset < 0.0, defined
