"""Surface metrics: visible-surface sampling, Chamfer distance and EMD (paper §4).

Protocol
--------
* **Visible surface.** A shape is scanned by orthographic ray casting from ``n_views``
  directions spread evenly on the sphere (a Fibonacci lattice). Each view is a square
  ``raster x raster`` grid of parallel rays covering the shape's bounding sphere; the
  first hit of every ray is kept. Only surface seen from outside is sampled, so the
  parts of a primitive buried inside another primitive (or inside a closed input) never
  contribute. Exactly ``n_points`` are then drawn from all the hits with a seeded RNG
  (without replacement when there are enough hits), so the sample is deterministic.
  For a set of primitives the scene holds all their tessellations at once.
* **Chamfer distance**: ``mean_a min_b |a - b| + mean_b min_a |a - b|`` (L2, not squared).
* **EMD**: the exact optimal-transport mean distance between ``n`` points drawn from each
  set. With equal counts and equal weights the optimal plan is a one-to-one matching
  (Birkhoff), so this is the assignment problem's optimum; it is solved by POT's network
  simplex, which reaches the same value as an assignment solver in a more even time (an
  assignment solver slows down most when the two sets lie far apart). EMD falls as ``n``
  grows, so always state ``n`` (2,000 in :func:`lightsq.metrics.evaluate`).
"""

from __future__ import annotations

import os
import sys
import warnings

import numpy as np
import open3d as o3d
from scipy.spatial import cKDTree
from scipy.spatial.distance import cdist

from lightsq.geometry import superquadric

_GOLDEN_ANGLE = np.pi * (3.0 - np.sqrt(5.0))
#: Network-simplex iterations allowed. The development meshes' 2,000-point problems took
#: 32,000-64,000 (the least power-of-two multiple of 1,000 that reached the optimum).
_EMD_MAX_ITER = 10**7
#: POT imports every array library it finds installed (PyTorch, JAX, ...) to offer them
#: as backends; the EMD here needs NumPy only.
_POT_BACKENDS_OFF = ("POT_BACKEND_DISABLE_PYTORCH", "POT_BACKEND_DISABLE_JAX",
                     "POT_BACKEND_DISABLE_CUPY", "POT_BACKEND_DISABLE_TENSORFLOW")


def transport_solver():
    """POT's exact EMD solver (``ot.emd2``), imported on first use.

    Importing POT costs ~0.3 s, which only a process that evaluates pays: the evaluate
    stage asks for it when built, before any job's clock starts. Unless POT is
    imported already, its optional backends are turned off for the import, which spares
    a process loading PyTorch or JAX (seconds and hundreds of MB) where they are
    installed; code that later uses POT with those arrays in the same process must then
    import POT first.
    """
    saved = {k: os.environ.get(k) for k in _POT_BACKENDS_OFF}
    if "ot" not in sys.modules:
        os.environ.update(dict.fromkeys(_POT_BACKENDS_OFF, "1"))
    try:
        import ot
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    return ot.emd2


def fibonacci_directions(n: int) -> np.ndarray:
    """``(n, 3)`` unit vectors spread evenly on the sphere."""
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    phi = _GOLDEN_ANGLE * k
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def _view_basis(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors spanning the image plane of view direction ``d``."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(d[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(d, helper)
    u /= np.linalg.norm(u)
    return u, np.cross(d, u)


def visible_hits(vertices: np.ndarray, faces: np.ndarray, n_views: int = 100, raster: int = 64) -> np.ndarray:
    """All first-hit points of the orthographic scans (before subsampling).

    Parameters
    ----------
    vertices : (n, 3) float
    faces : (m, 3) int
    n_views : int
        Number of view directions (Fibonacci sphere).
    raster : int
        Rays per side of each view's square raster.

    Returns
    -------
    hits : (h, 3) float64
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    centre = 0.5 * (vertices.min(axis=0) + vertices.max(axis=0))
    radius = float(np.linalg.norm(vertices - centre, axis=1).max())
    if radius == 0.0 or len(faces) == 0:
        return np.zeros((0, 3))
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(vertices.astype(np.float32)),
                        o3d.core.Tensor(np.asarray(faces, dtype=np.uint32)))
    # Pixel centres over [-r, r]^2, so the raster covers the bounding sphere's disc.
    s = radius * ((np.arange(raster) + 0.5) * (2.0 / raster) - 1.0)
    gx, gy = (g.ravel() for g in np.meshgrid(s, s, indexing="ij"))
    rays = []
    for d in fibonacci_directions(n_views):
        u, v = _view_basis(d)
        # Start outside the bounding sphere and look inwards along d.
        origins = centre - 2.0 * radius * d + gx[:, None] * u + gy[:, None] * v
        rays.append(np.hstack([origins, np.broadcast_to(d, origins.shape)]))
    rays = np.concatenate(rays)
    t_hit = scene.cast_rays(o3d.core.Tensor(rays.astype(np.float32)))["t_hit"].numpy()
    ok = np.isfinite(t_hit)
    return rays[ok, :3] + t_hit[ok, None].astype(np.float64) * rays[ok, 3:]


def visible_surface_points(vertices: np.ndarray, faces: np.ndarray, n_points: int = 10000,
                           n_views: int = 100, seed: int = 0, raster: int = 64) -> np.ndarray:
    """``n_points`` points drawn from the surface visible from outside.

    Parameters
    ----------
    vertices : (n, 3) float
    faces : (m, 3) int
        A triangle mesh (for primitives: all their tessellations in one mesh).
    n_points : int
    n_views : int
    seed : int
        Seeds the subsampling; the scans themselves are deterministic.
    raster : int
        Rays per side of each view (``n_views * raster**2`` rays in all).

    Returns
    -------
    points : (n_points, 3) float64

    Raises
    ------
    ValueError
        If no ray hits the mesh (empty or degenerate input).
    """
    hits = visible_hits(vertices, faces, n_views=n_views, raster=raster)
    if len(hits) == 0:
        raise ValueError("no ray hit the mesh: nothing to sample")
    rng = np.random.default_rng(seed)
    pick = rng.choice(len(hits), size=n_points, replace=len(hits) < n_points)
    return hits[pick]


def chamfer_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Symmetric Chamfer distance: sum of both directional mean L2 NN distances.

    Parameters
    ----------
    a : (n, 3) float
    b : (k, 3) float
    """
    da, _ = cKDTree(b).query(a)
    db, _ = cKDTree(a).query(b)
    return float(da.mean() + db.mean())


def earth_movers_distance(a: np.ndarray, b: np.ndarray, n: int = 2000, seed: int = 0) -> float:
    """Exact EMD (mean transport distance) between ``n`` points drawn from each set.

    Parameters
    ----------
    a : (na, 3) float
    b : (nb, 3) float
    n : int
        Points used from each set; a set with fewer points is used whole and the other
        is subsampled to the same count. A set of exactly ``n`` points is used whole.
    seed : int

    Returns
    -------
    float
        ``min_σ mean_i |a_i - b_σ(i)|`` over one-to-one matchings σ.

    Raises
    ------
    ValueError
        If either set is empty or a coordinate is not finite.
    RuntimeError
        If the solver ends without an optimum (it is allowed far more iterations than
        2,000-point problems take), so an inexact value is never returned.
    """
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    m = min(n, len(a), len(b))
    if m == 0:
        raise ValueError(f"EMD: a point set is empty ({len(a)} and {len(b)} points)")
    rng = np.random.default_rng(seed)
    a = a[rng.choice(len(a), size=m, replace=False)]
    b = b[rng.choice(len(b), size=m, replace=False)]
    cost = cdist(a, b)
    if not np.isfinite(cost).all():
        raise ValueError("EMD: a point has a coordinate that is not finite")
    weights = np.full(m, 1.0 / m)
    with warnings.catch_warnings():  # a failure is raised below, with the problem's size
        warnings.simplefilter("ignore", UserWarning)
        value, info = transport_solver()(weights, weights, cost, numItermax=_EMD_MAX_ITER,
                                         log=True)
    if info["result_code"] != 1:  # 1: optimal
        raise RuntimeError(f"EMD: the network simplex ended without an optimum on {m} points "
                           f"in at most {_EMD_MAX_ITER} iterations ({info['warning']})")
    return float(value)


def tessellate_all(primitives, n_lat: int = 24, n_lon: int = 48) -> tuple[np.ndarray, np.ndarray]:
    """All primitives' tessellations as one triangle soup, in their own frame.

    Returns
    -------
    vertices : (v, 3) float64
    faces : (f, 3) int64
    """
    verts, faces, offset = [], [], 0
    for prim in primitives:
        v, f = superquadric.tessellate(*prim.params(), n_lat=n_lat, n_lon=n_lon)
        verts.append(v)
        faces.append(f + offset)
        offset += len(v)
    if not verts:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    return np.concatenate(verts), np.concatenate(faces)
