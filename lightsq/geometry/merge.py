"""Adaptive merging of convex parts by geometric continuity (§3.3.1).

Two adjacent parts ``C1``, ``C2`` (they share faces between 6-neighbouring voxels; the
shared faces are the interface ``Gamma``) are scored by

    S_curv = 1 - 1/|Gamma'| sum_{p in Gamma'} min(|H1(p) - H2(p)| / H_max, 1)     (S_curv)
    S_vol  = (Vol C1 + Vol C2) / Vol CH(C1 u C2)                                   (S_vol)
    S      = beta S_curv + gamma S_vol                                              (S)

and merged greedily, best pair first, while the best ``S > tau_m`` (Appendix: beta = 0.4,
gamma = 0.6, tau_m = 0.7).

What "the mean curvature on each side" means here. ``Gamma`` is a volumetric cut, mostly
through the shape's interior, where the curvature of an SDF's level sets says nothing about
the surface. So ``H_i(p)`` is the mean, over the *shape's surface voxels* (inside voxels
with an outside 6-neighbour, :func:`~lightsq.geometry.curvature.surface_voxels`) that
belong to part ``C_i`` and lie within ``radius`` voxels of the face ``p``, of the SDF's
mean curvature (:func:`~lightsq.geometry.curvature.mean_curvature`, 1/length units in the
normalized frame). ``Gamma'`` keeps the faces that have surface voxels of *both* parts
within the radius, i.e. where the cut meets the surface. Two halves of one smooth solid
therefore see the same surface on both sides of every such face (``S_curv ~ 1``), while a
thin neck (convex, ``H ~ 1/(2 r)``) meeting a flat box face (``H ~ 0``, negative in the
crease) differs by about ``1/(2 r)``. Each term is capped at 1 (``H_max`` is "the maximum
expected difference"). An interface that never reaches the surface (``Gamma'`` empty, e.g.
around a purely interior part) has no curvature evidence against continuity and gets
``S_curv = 1``; the decision is then the volumetric term's.

Volumes are voxel counts; the hull is that of the voxels' *corners* (so one box cut in two
gives ``S_vol = 1`` exactly). A part's hull is computed once from the corners of its
row-extreme voxels (a corner of any other voxel lies between two corners of its row), and
the hull of a union is the hull of the parts' hull vertices.
"""

from __future__ import annotations

import networkx as nx
import numpy as np
from scipy.spatial import ConvexHull, QhullError, cKDTree

from lightsq.geometry.curvature import mean_curvature, surface_voxels
from lightsq.geometry.grid import Grid

_CORNERS = np.array([[dx, dy] for dx in (0, 1) for dy in (0, 1)], dtype=np.float64)


def _compact(labels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Relabel parts to ``0..P-1`` by ascending original id; returns (compact, ids)."""
    ids = np.unique(labels[labels >= 0])
    compact = np.full(labels.shape, -1, dtype=np.int32)
    inside = labels >= 0
    compact[inside] = np.searchsorted(ids, labels[inside]).astype(np.int32)
    return compact, ids


def _interface_faces(compact: np.ndarray):
    """Faces between 6-neighbouring voxels of different parts.

    Returns
    -------
    pa, pb : (F,) int32
        The two parts, ``pa < pb``.
    mid : (F, 3) float
        Face centres in index space (voxel ``i`` has its centre at ``i``).
    """
    pas, pbs, mids = [], [], []
    for axis in range(3):
        lo = [slice(None)] * 3
        hi = [slice(None)] * 3
        lo[axis], hi[axis] = slice(0, -1), slice(1, None)
        a, b = compact[tuple(lo)], compact[tuple(hi)]
        hit = (a >= 0) & (b >= 0) & (a != b)
        idx = np.argwhere(hit).astype(np.float64)
        idx[:, axis] += 0.5
        la, lb = a[hit], b[hit]
        pas.append(np.minimum(la, lb))
        pbs.append(np.maximum(la, lb))
        mids.append(idx)
    return np.concatenate(pas), np.concatenate(pbs), np.concatenate(mids)


def _part_hull_points(compact: np.ndarray, n_parts: int) -> list[np.ndarray]:
    """Hull vertices (index-space voxel corners) of every part, ``(m_p, 3)`` each."""
    idx = np.nonzero(compact >= 0)  # C order: z runs fastest within each (x, y) row
    lab = compact[idx]
    order = np.argsort(lab, kind="stable")
    lab = lab[order]
    x, y, z = (c[order] for c in idx)
    new_row = np.ones(lab.size, dtype=bool)
    new_row[1:] = (lab[1:] != lab[:-1]) | (x[1:] != x[:-1]) | (y[1:] != y[:-1])
    row_start = np.flatnonzero(new_row)
    row_end = np.append(row_start[1:], lab.size) - 1
    out = []
    bounds = np.searchsorted(lab[row_start], np.arange(n_parts + 1))
    for p in range(n_parts):
        s, e = row_start[bounds[p]:bounds[p + 1]], row_end[bounds[p]:bounds[p + 1]]
        rows = np.stack([x[s], y[s]], axis=1).astype(np.float64)
        zs = np.concatenate([z[s].astype(np.float64), z[e] + 1.0])
        rows = np.concatenate([rows, rows])
        pts = (rows[:, None, :] + _CORNERS[None]).reshape(-1, 2)
        pts = np.column_stack([pts, np.repeat(zs, 4)])
        out.append(_hull(pts)[1])
    return out


def _hull(points: np.ndarray) -> tuple[float, np.ndarray]:
    """Volume and vertices of the convex hull of ``(n, 3)`` points (``QJ`` if degenerate)."""
    try:
        h = ConvexHull(points)
    except QhullError:
        h = ConvexHull(points, qhull_options="QJ")
    return float(h.volume), points[h.vertices]


class _Scorer:
    """Edge scores of the current grouping of the original parts."""

    def __init__(self, compact, sdf, grid, n_parts, *, radius, sigma, h_max):
        self.h_max = float(h_max)
        pa, pb, mid = _interface_faces(compact)
        pair_codes = pa.astype(np.int64) * n_parts + pb
        order = np.argsort(pair_codes, kind="stable")
        pa, pb, mid, pair_codes = pa[order], pb[order], mid[order], pair_codes[order]
        codes, first, counts = np.unique(pair_codes, return_index=True, return_counts=True)
        self.pairs = np.stack([codes // n_parts, codes % n_parts], axis=1).astype(int)
        self.pair_faces = counts
        self.face_start = np.append(first, pa.size)

        # Mean curvature at the shape's surface voxels (computed on the shape's bounding box).
        inside = compact >= 0
        surf = surface_voxels(inside)
        pad = int(np.ceil(4 * sigma)) + 2
        nz = np.argwhere(inside)
        lo = np.maximum(nz.min(0) - pad, 0)
        hi = np.minimum(nz.max(0) + 1 + pad, compact.shape)
        box = tuple(slice(a, b) for a, b in zip(lo, hi))
        H = mean_curvature(sdf[box], grid.voxel, sigma=sigma)
        s_idx = np.argwhere(surf)
        self.surf_part = compact[surf]
        self.surf_h = H[tuple((s_idx - lo).T)].astype(np.float64)

        # Surface voxels within `radius` of each face, grouped like the faces (by pair).
        if mid.shape[0] and s_idx.shape[0]:
            near = cKDTree(mid).sparse_distance_matrix(
                cKDTree(s_idx.astype(np.float64)), radius, output_type="ndarray")
            ent = np.lexsort((near["j"], near["i"]))
            self.ent_face = near["i"][ent].astype(np.int64)
            self.ent_surf = near["j"][ent].astype(np.int64)
        else:
            self.ent_face = np.zeros(0, np.int64)
            self.ent_surf = np.zeros(0, np.int64)
        self.ent_start = np.searchsorted(self.ent_face, self.face_start)

    def s_curv(self, root, g1, g2, pair_ids) -> tuple[float, int, int]:
        """S_curv of groups ``g1``, ``g2`` whose interface is the original ``pair_ids``.

        Returns (S_curv, |Gamma|, |Gamma'|).
        """
        n_faces = int(self.pair_faces[pair_ids].sum())
        parts = [np.arange(self.ent_start[k], self.ent_start[k + 1]) for k in pair_ids]
        ent = np.concatenate(parts) if parts else np.zeros(0, np.int64)
        if ent.size == 0:
            return 1.0, n_faces, 0
        faces, inv = np.unique(self.ent_face[ent], return_inverse=True)
        side = root[self.surf_part[self.ent_surf[ent]]]
        h = self.surf_h[self.ent_surf[ent]]
        w1, w2 = (side == g1).astype(float), (side == g2).astype(float)
        c1 = np.bincount(inv, w1, faces.size)
        c2 = np.bincount(inv, w2, faces.size)
        ok = (c1 > 0) & (c2 > 0)
        if not ok.any():
            return 1.0, n_faces, 0
        h1 = np.bincount(inv, w1 * h, faces.size)[ok] / c1[ok]
        h2 = np.bincount(inv, w2 * h, faces.size)[ok] / c2[ok]
        term = np.minimum(np.abs(h1 - h2) / self.h_max, 1.0)
        return float(np.clip(1.0 - term.mean(), 0.0, 1.0)), n_faces, int(ok.sum())


def s_vol(count1: int, count2: int, hull_points1: np.ndarray, hull_points2: np.ndarray):
    """Eq. (S_vol): ``(Vol C1 + Vol C2) / Vol CH(C1 u C2)`` with voxel-count volumes.

    Parameters
    ----------
    count1, count2 : int
        Voxel counts of the two parts.
    hull_points1, hull_points2 : (m, 3) float
        Voxel corners (index space, unit voxels) whose hull is each part's hull.

    Returns
    -------
    (float, (k, 3) float)
        The score and the vertices of the union's hull (reused when the pair merges).
    """
    vol, verts = _hull(np.vstack([hull_points1, hull_points2]))
    return float(count1 + count2) / max(vol, 1e-12), verts


def adaptive_merge(labels: np.ndarray, sdf: np.ndarray, grid: Grid, *, beta: float = 0.4,
                   gamma: float = 0.6, threshold: float = 0.7, h_max: float = 10.0,
                   radius: float = 3.0, sigma: float = 1.0):
    """Greedily merge adjacent parts while ``beta S_curv + gamma S_vol > threshold``.

    Parameters
    ----------
    labels : (r, r, r) int
        Part id per voxel, ``-1`` outside the shape.
    sdf : (r, r, r) float
        The full SDF (negative inside), frame units; its level-set curvature supplies ``H``.
    grid : Grid
        The grid of ``labels`` and ``sdf`` (gives the voxel size ``V``).
    beta, gamma, threshold : float
        ``beta``, ``gamma`` and ``tau_m`` of Eq. (S) (paper: 0.4, 0.6, 0.7).
    h_max : float
        ``H_max`` of Eq. (S_curv), in 1/length of the normalized frame. The default 10 is
        the curvature difference between a plane and a cylinder of radius 0.05 (2.5 voxels
        at 100^3): a rod that thin meeting a flat face scores ``S_curv = 0``.
    radius : float
        Neighbourhood, in voxels, around each interface face from which each side's
        surface voxels (and their curvature) are taken.
    sigma : float
        Gaussian smoothing of the SDF (voxels) before differentiating it.

    Returns
    -------
    new_labels : (r, r, r) int32
        Merged parts ``0..Q-1``, numbered by ascending smallest original label of the
        group; ``-1`` stays outside.
    graph : networkx.Graph
        Nodes ``0..Q-1`` with ``voxels`` (count) and ``parts`` (original labels); edges
        between adjacent merged parts with ``s_curv``, ``s_vol``, ``score``, ``faces``
        (``|Gamma|``) and ``curv_faces`` (``|Gamma'|``).

    Notes
    -----
    Greedy agglomeration: score every edge; while the best score exceeds ``threshold``,
    merge that pair (ties: the lexicographically smallest pair of group ids), let the group
    keep the smaller id, and rescore the merged group's edges. The curvature field, the
    per-face surface neighbourhoods and the per-part hulls are computed once; a merged
    interface is the union of original interfaces, so rescoring needs no new grid pass.
    See the module docstring for the exact ``H_1(p)``, ``H_2(p)`` used.
    """
    labels = np.asarray(labels)
    if labels.shape != grid.shape or np.shape(sdf) != grid.shape:
        raise ValueError(f"labels {labels.shape} and sdf {np.shape(sdf)} must be {grid.shape}")
    compact, ids = _compact(labels)
    n = ids.size
    if n == 0:
        return compact, nx.Graph()
    scorer = _Scorer(compact, np.asarray(sdf), grid, n, radius=radius, sigma=sigma, h_max=h_max)
    counts = np.bincount(compact[compact >= 0], minlength=n).astype(np.int64)
    hulls = _part_hull_points(compact, n)
    root = np.arange(n)

    def score(u, v, pair_ids):
        sc, nf, ncf = scorer.s_curv(root, u, v, pair_ids)
        sv, verts = s_vol(counts[u], counts[v], hulls[u], hulls[v])
        sv = float(sv)
        return dict(s_curv=sc, s_vol=sv, score=float(beta * sc + gamma * sv), faces=nf,
                    curv_faces=ncf, pairs=pair_ids, verts=verts)

    edges = {}
    for k, (p, q) in enumerate(scorer.pairs):
        edges[(int(p), int(q))] = score(int(p), int(q), np.array([k]))

    while edges:
        (u, v), best = max(edges.items(), key=lambda kv: (kv[1]["score"], -kv[0][0], -kv[0][1]))
        if not best["score"] > threshold:
            break
        root[root == v] = u  # u < v: a group keeps its smallest original index
        counts[u] += counts[v]
        hulls[u] = best["verts"]
        del edges[(u, v)]
        for key in [k for k in edges if v in k or u in k]:
            w = key[0] if key[1] in (u, v) else key[1]
            pairs = edges.pop(key)["pairs"]
            new = (min(u, w), max(u, w))
            merged = edges.get(new, {}).get("pairs")
            edges[new] = {"pairs": pairs if merged is None else np.concatenate([merged, pairs])}
        for key in [k for k in edges if u in k]:
            edges[key] = score(key[0], key[1], np.sort(edges[key]["pairs"]))

    groups = np.unique(root)  # ascending = by smallest original label
    new_of_root = np.full(n, -1, dtype=np.int32)
    new_of_root[groups] = np.arange(groups.size, dtype=np.int32)
    new_of_part = new_of_root[root]
    new_labels = np.full(labels.shape, -1, dtype=np.int32)
    inside = compact >= 0
    new_labels[inside] = new_of_part[compact[inside]]

    graph = nx.Graph()
    for g in groups:
        graph.add_node(int(new_of_root[g]), voxels=int(counts[g]),
                       parts=[int(i) for i in ids[root == g]])
    for (u, v), e in sorted(edges.items()):
        graph.add_edge(int(new_of_root[u]), int(new_of_root[v]), s_curv=e["s_curv"],
                       s_vol=e["s_vol"], score=e["score"], faces=e["faces"],
                       curv_faces=e["curv_faces"])
    return new_labels, graph


def no_merge(labels: np.ndarray, sdf: np.ndarray | None = None, grid: Grid | None = None,
             **score_kwargs):
    """The ``none`` variant: keep every part; return the labels and their adjacency graph.

    Parameters
    ----------
    labels : (r, r, r) int
        Part id per voxel, ``-1`` outside.
    sdf, grid : optional
        When both are given, edges also carry ``s_curv``, ``s_vol`` and ``score`` (as
        :func:`adaptive_merge` with an unreachable threshold; ``score_kwargs`` are passed on).

    Returns
    -------
    new_labels : (r, r, r) int32
        The parts renumbered ``0..P-1`` by ascending original label (unchanged when the
        input already is ``0..P-1``).
    graph : networkx.Graph
        Nodes with ``voxels`` and ``parts``; edges with ``faces`` (shared voxel faces).
    """
    if sdf is not None and grid is not None:
        return adaptive_merge(labels, sdf, grid, threshold=np.inf, **score_kwargs)
    compact, ids = _compact(np.asarray(labels))
    counts = np.bincount(compact[compact >= 0], minlength=ids.size)
    graph = nx.Graph()
    for i in range(ids.size):
        graph.add_node(i, voxels=int(counts[i]), parts=[int(ids[i])])
    if ids.size:
        pa, pb, _ = _interface_faces(compact)
        pairs, nf = np.unique(np.stack([pa, pb], axis=1), axis=0, return_counts=True)
        for (p, q), c in zip(pairs, nf):
            graph.add_edge(int(p), int(q), faces=int(c))
    return compact, graph
