"""Canonical orientation of a mesh: the rotation that lets axis-aligned stages see its parts
squarely.

Slice planes, the convex split's cuts and the voxel grid are all axis-aligned, so a shape
turned in its file is cut differently from the same shape upright. These functions pick a
rotation ``R`` (its columns are the canonical axes, in the input's coordinates; canonical
coordinates are ``y = R^T x``) from a small candidate set:

- the input's own axes;
- the principal axes of the surface (area-weighted second moments);
- boxes flush with a face of the convex hull: a minimum-volume bounding box has a face on a
  hull face in most cases (O'Rourke 1985 shows it has two edges on hull faces; one face is
  the usual case and a good approximation), and the hull face's normal plus the
  smallest-area rectangle of the projection on that plane give the box's axes;
- for a shape of revolution (a dumbbell, a snowman, a vase), its axis
  (:func:`revolution_axis`), which no box finds: every box about it is as small.

Every rotation is reported closest to the input's axes (:func:`nearest_to_input`): a
rotation and its column permutations and sign flips describe the same box, and the one
with the largest trace turns the input the least.
"""

from __future__ import annotations

import itertools

import numpy as np
from scipy.spatial import ConvexHull, QhullError, cKDTree

from . import superquadric as sq

#: The 48 signed permutation matrices, in a fixed order (ties go to the first).
_SIGNED_PERMUTATIONS = np.array([
    np.eye(3)[:, list(perm)] * np.array(signs)
    for perm in itertools.permutations(range(3))
    for signs in itertools.product((1.0, -1.0), repeat=3)])


def nearest_to_input(R: np.ndarray) -> np.ndarray:
    """The column permutation and sign flip of ``R`` closest to the identity.

    Parameters
    ----------
    R : (3, 3) float
        Orthonormal; its columns are axes.

    Returns
    -------
    (3, 3) float64
        A rotation (determinant +1) with the same axes up to order and sign, of largest
        trace; exact ties go to the first signed permutation in a fixed order.
    """
    return _least_turning(R, _SIGNED_PERMUTATIONS)


def _least_turning(R: np.ndarray, perms: np.ndarray) -> np.ndarray:
    """Of ``R @ P`` for the signed permutations ``perms``, the rotation of largest trace."""
    cands = np.asarray(R, dtype=np.float64) @ perms
    ok = np.linalg.det(cands) > 0
    trace = np.where(ok, np.round(np.trace(cands, axis1=1, axis2=2), 9), -np.inf)
    return cands[int(np.argmax(trace))]


def pca_axes(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Principal axes of the surface, largest variance first.

    Parameters
    ----------
    vertices : (n, 3) float
    faces : (m, 3) int

    Returns
    -------
    (3, 3) float64
        Columns: the eigenvectors of the area-weighted covariance of the face centroids.
    """
    return _moments(*_face_frame(vertices, faces))[1][:, ::-1]


def surface_alignment(vertices: np.ndarray, faces: np.ndarray, R: np.ndarray) -> float:
    """How square the surface sits to the columns of ``R``: the area-weighted mean over the
    faces of ``max_k |n . r_k|`` (1 for a box along them, about 0.83 for a sphere).

    Parameters
    ----------
    vertices : (n, 3) float
    faces : (m, 3) int
    R : (3, 3) float
    """
    tri = np.asarray(vertices, dtype=np.float64)[np.asarray(faces)]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area = np.linalg.norm(n, axis=1)
    cos = np.abs(n @ R).max(axis=1) / np.maximum(area, 1e-300)
    return float(cos @ area / max(area.sum(), 1e-300))


def box_volume(points: np.ndarray, R: np.ndarray) -> float:
    """Volume of the bounding box of ``points`` ``(n, 3)`` along the columns of ``R``."""
    y = np.asarray(points) @ R
    return float(np.prod(y.max(axis=0) - y.min(axis=0)))


def _plane_basis(normal: np.ndarray, anchor: np.ndarray) -> np.ndarray:
    """``(3, 3)``: columns ``u, v, normal`` right-handed, ``u`` along ``anchor`` projected
    onto the plane."""
    u = anchor - (anchor @ normal) * normal
    u /= np.linalg.norm(u)
    return np.stack([u, np.cross(normal, u), normal], axis=1)


def flush_boxes(points: np.ndarray, normal: np.ndarray, tie: float) -> list[tuple[float, np.ndarray]]:
    """Bounding boxes of ``points`` with one axis along ``normal``, nearly smallest first.

    The in-plane axes are each edge direction of the projection's 2-D hull (the smallest
    rectangle has a side on a hull edge) and the input axis most perpendicular to
    ``normal``, projected: for a round section, where every direction is nearly as good,
    that one keeps the input's axes.

    Parameters
    ----------
    points : (n, 3) float
        Convex hull vertices.
    normal : (3,) float
        Unit vector.
    tie : float
        Boxes within ``(1 + tie)`` of this normal's smallest volume are all returned.

    Returns
    -------
    list of (volume, (3, 3) rotation)
    """
    normal = np.asarray(normal, dtype=np.float64)
    anchor = np.eye(3)[int(np.argmin(np.abs(normal)))]
    basis = _plane_basis(normal, anchor)
    y = points @ basis
    height = float(np.ptp(y[:, 2]))
    uv = y[:, :2]
    try:
        ring = uv[ConvexHull(uv).vertices]
        edges = np.roll(ring, -1, axis=0) - ring
    except QhullError:  # collinear projection: the anchor direction is as good as any
        ring, edges = uv, np.zeros((0, 2))
    angles = np.concatenate([[0.0], np.arctan2(edges[:, 1], edges[:, 0]) % (np.pi / 2)])
    c, s = np.cos(angles), np.sin(angles)
    a = ring @ np.stack([c, s])            # (k, n_angles): extent along each direction
    b = ring @ np.stack([-s, c])
    areas = np.ptp(a, axis=0) * np.ptp(b, axis=0)
    keep = np.flatnonzero(areas <= (1.0 + tie) * areas.min())
    out = []
    for i in keep:
        turn = np.array([[c[i], -s[i], 0.0], [s[i], c[i], 0.0], [0.0, 0.0, 1.0]])
        out.append((float(areas[i] * height), basis @ turn))
    return out


def _hull_normals(hull: ConvexHull, count: int) -> np.ndarray:
    """The ``count`` hull face normals of largest total area (coplanar facets merged),
    ``(k, 3)``, each up to sign."""
    tri = hull.points[hull.simplices]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    n = hull.equations[:, :3]
    n = n * np.where(n[np.arange(len(n)), np.argmax(np.abs(n), axis=1)] < 0, -1.0, 1.0)[:, None]
    groups, inverse = np.unique(np.round(n, 4), axis=0, return_inverse=True)
    total = np.bincount(inverse.ravel(), weights=area, minlength=len(groups))
    order = np.argsort(-total, kind="stable")[:count]
    return groups[order] / np.linalg.norm(groups[order], axis=1, keepdims=True)


def _least_turn(boxes: list[tuple[float, np.ndarray]], tie: float) -> np.ndarray:
    """Of the boxes within ``(1 + tie)`` of the smallest, the rotation that turns the input
    least (largest trace after :func:`nearest_to_input`; exact ties to the first)."""
    low = min(v for v, _ in boxes)
    rots = [nearest_to_input(R) for v, R in boxes if v <= (1.0 + tie) * low]
    return rots[int(np.argmax(np.round([np.trace(R) for R in rots], 6)))]


def min_box_rotation(vertices: np.ndarray, faces: np.ndarray, keep: float = 0.1,
                     tie: float = 0.001, keep_angle: float = 10.0, min_gain: float = 0.03,
                     max_normals: int = 64, revolution: float = 1.2,
                     revolution_gain: float = 0.02) -> tuple[np.ndarray, str]:
    """The orientation of a near-minimum-volume bounding box, preferring the input's axes.

    A shape of revolution (:func:`revolution_axis` with ``max_ratio=revolution``; 0 turns
    this off) is settled first, by its axis (:func:`revolution_rotation` with
    ``min_gain=revolution_gain``), rule ``axis``: every box about that axis is nearly as
    small, so box volume and surface alignment cannot see it, and a dumbbell tilted 30
    degrees would be cut as it comes (measured: N 121 for 3 parts).

    Otherwise, candidates are boxes (:func:`flush_boxes`) with one axis along an input axis (*turns*),
    along a principal axis (*principal boxes*) or along the normal of one of the largest
    hull faces, each scored by its volume. The rule, first match wins, with ``V*`` the
    smallest volume found:

    1. ``input``: the input's axes when their box is within ``(1 + keep) V*``: an asset
       that is already square to its axes is left alone.
    2. ``turn``: when the box rule 3 would pick has an axis within ``keep_angle`` degrees
       of an input axis, the best turn about that input axis instead (that axis kept, so
       an upright asset spun about its up axis stays upright).
    3. ``tilt``: a principal box when one is within ``(1 + keep) V*``, else the smallest
       box. On a symmetric shape the principal axes are its symmetry axes, which its parts
       line up with, where the smallest box of a rounded shape may sit a little askew.

    A turn or tilt is taken only when it squares the surface to the axes by at least
    ``min_gain`` (:func:`surface_alignment`); otherwise the input's axes stay (``input``).
    Box volume alone would tip organic assets over: an animal with a long tail or a plane
    with swept wings has a smaller box askew (up to half the volume on generated meshes),
    but turning it squares nothing (gains of -0.05 to 0.02 measured on such meshes, 0.04
    to 0.18 on tilted shapes built from boxes and cylinders).

    Among the boxes that tie within the chosen group (``(1 + tie)`` of its smallest), the one
    that turns the input least wins (:func:`_least_turn`), so symmetric shapes (a sphere, a
    cube, a cylinder) and slightly perturbed copies get the same rotation.

    Parameters
    ----------
    vertices : (n, 3) float
    faces : (m, 3) int
    keep, tie : float
        Relative volume tolerances of the rule and of ties.
    keep_angle : float
        Degrees within which a tilted box's axis counts as an input axis.
    min_gain : float
        Least :func:`surface_alignment` gain of a turn or tilt over the input's axes.
    max_normals : int
        Hull face directions tried (largest total area first).
    revolution : float
        Largest sample-distance ratio of a shape of revolution; 0: no ``axis`` rule.
    revolution_gain : float
        Least gain in squared surface share of a turn about a shape of revolution's axis
        (:func:`revolution_rotation`).

    Returns
    -------
    R : (3, 3) float64
        Rotation; columns are the canonical axes in the input's coordinates.
    rule : str
        ``"axis"``, ``"input"``, ``"turn"`` or ``"tilt"``.
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    axis = revolution_axis(vertices, faces, max_ratio=revolution) if revolution > 0 else None
    if axis is not None:
        return revolution_rotation(vertices, faces, axis, min_gain=revolution_gain), "axis"
    try:
        hull = ConvexHull(vertices)
    except QhullError:  # flat or degenerate: no volume to compare
        return np.eye(3), "input"
    pts = hull.points[hull.vertices]

    def boxes(normals):
        return [box for n in normals for box in flush_boxes(pts, n, tie)]

    principal = boxes(pca_axes(vertices, faces).T)
    tilts = principal + boxes(_hull_normals(hull, max_normals))
    best = min(v for v, _ in tilts)
    if box_volume(pts, np.eye(3)) <= (1.0 + keep) * best:
        return np.eye(3), "input"
    tilt = _least_turn(principal if min(v for v, _ in principal) <= (1.0 + keep) * best else tilts, tie)
    kept = np.flatnonzero(np.diag(tilt) >= np.cos(np.radians(keep_angle)))
    R, rule = (_least_turn(boxes(np.eye(3)[kept[:1]]), tie), "turn") if len(kept) else (tilt, "tilt")
    if surface_alignment(vertices, faces, R) < surface_alignment(vertices, faces, np.eye(3)) + min_gain:
        return np.eye(3), "input"
    return R, rule


def _face_frame(vertices: np.ndarray, faces: np.ndarray):
    """Triangles ``(m, 3, 3)``, their areas and the surface's area-weighted centroid."""
    tri = np.asarray(vertices, dtype=np.float64)[np.asarray(faces)]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    w = area / max(area.sum(), 1e-300)
    return tri, area, w @ tri.mean(axis=1)


def _moments(tri: np.ndarray, area: np.ndarray, centre: np.ndarray):
    """Eigenvalues (ascending) and eigenvectors of the area-weighted covariance of the
    face centroids."""
    w = area / max(area.sum(), 1e-300)
    d = tri.mean(axis=1) - centre
    return np.linalg.eigh((d * w[:, None]).T @ d)


def _surface_samples(tri: np.ndarray, area: np.ndarray, n: int, seed: int) -> np.ndarray:
    """``n`` points uniform on the triangles (by area), from a seeded generator, ``(n, 3)``."""
    rng = np.random.default_rng(seed)
    idx = rng.choice(len(tri), size=n, p=area / max(area.sum(), 1e-300))
    r1, r2 = rng.random(n), rng.random(n)
    s = np.sqrt(r1)
    t = tri[idx]
    return t[:, 0] * (1 - s)[:, None] + t[:, 1] * (s * (1 - r2))[:, None] \
        + t[:, 2] * (s * r2)[:, None]


def _turn(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation by ``angle`` about the unit vector ``axis``."""
    return sq.rotation_from_increment(np.eye(3), np.asarray(axis, dtype=np.float64) * angle)


def revolution_axis(vertices: np.ndarray, faces: np.ndarray, tie: float = 0.1,
                    max_ratio: float = 1.2, samples: int = 4000) -> np.ndarray | None:
    """The axis of a shape of revolution, or None.

    A candidate is a principal axis whose two other second moments tie within ``tie``
    (relative) while its own differs by more: one distinct axis, so a sphere or a cube,
    with none, has no candidate. The shape is taken as one of revolution about it when
    turning a surface sample about it (by 45 and 60 degrees, through the centroid, so any
    symmetry finer than 15 degrees passes) leaves the points at most ``max_ratio`` times
    as far (mean nearest distance) from a second, independent sample as the unturned
    points are: the ratio is about 1 for a dumbbell or a snowman with a square hat
    (measured 1.00-1.08), and at least 1.32 about any principal axis of the 53 real meshes
    of the development data (a lamp post the nearest); tessellation and sample density
    cancel out in the ratio.

    Returns
    -------
    (3,) float64 or None
        Unit axis, signed towards the input axis it is nearest.
    """
    tri, area, centre = _face_frame(vertices, faces)
    vals, vecs = _moments(tri, area, centre)
    scale = max(vals.max(), 1e-300)
    cand = [k for k in range(3)
            if abs(vals[(k + 1) % 3] - vals[(k + 2) % 3]) <= tie * max(vals[(k + 1) % 3], vals[(k + 2) % 3])
            and min(abs(vals[k] - vals[(k + 1) % 3]), abs(vals[k] - vals[(k + 2) % 3])) > tie * scale]
    if len(cand) != 1:
        return None
    u = vecs[:, cand[0]]
    a = _surface_samples(tri, area, samples, 0)
    tree = cKDTree(_surface_samples(tri, area, samples, 1))
    base = max(float(tree.query(a)[0].mean()), 1e-300)
    for angle in (np.pi / 4, np.pi / 3):
        turned = (a - centre) @ _turn(u, angle).T + centre
        if float(tree.query(turned)[0].mean()) > max_ratio * base:
            return None
    k = int(np.argmax(np.abs(u)))
    return u if u[k] > 0 else -u


def revolution_rotation(vertices: np.ndarray, faces: np.ndarray, axis: np.ndarray,
                        min_gain: float = 0.02, steps: int = 180, upright: float = 1.0,
                        flat: float = 5.0) -> np.ndarray:
    """Canonical axes for a shape of revolution about ``axis``.

    The axis goes onto the input axis it is nearest, by the smallest rotation (none when
    it is within ``upright`` degrees: the input is upright already). Turns about the
    axis change nothing of the round body, so the one of ``steps`` in a quarter turn
    that squares most of the rest (a hat's box, a handle) is taken: the largest share of
    the surface whose normal is within ``flat`` degrees of an axis, if it gains at least
    ``min_gain`` over no turn; smaller gains and ties keep the least turn. That share,
    unlike :func:`surface_alignment`, is blind to a round body's tessellation: turning a
    marching-cubed dumbbell gains at most 0.013 of it at 64^3 and 0.003 at 96^3, squaring
    a snowman's hat 0.025-0.032.
    """
    k = int(np.argmax(np.abs(axis)))
    e = np.eye(3)[k]
    cross = np.cross(e, axis)
    sin = float(np.linalg.norm(cross))
    if np.degrees(np.arcsin(min(sin, 1.0))) <= upright:
        R = np.eye(3)
    else:
        R = _turn(cross / sin, float(np.arctan2(sin, e @ axis)))
    tri, area, _ = _face_frame(vertices, faces)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    angles = np.arange(steps) * (0.5 * np.pi / steps)
    cos = np.cos(np.radians(flat))
    share = np.array([area[np.abs(n @ (_turn(R[:, k], a) @ R)).max(axis=1) > cos].sum()
                      for a in angles]) / max(area.sum(), 1e-300)
    best = int(np.argmax(np.round(share, 9)))
    if share[best] - share[0] < min_gain:
        best = 0
    turned = _turn(R[:, k], float(angles[best])) @ R
    # the other two columns reordered and signed to turn the input least; column k stays
    # the axis (nearest_to_input alone could move the axis to a farther input axis)
    return _least_turning(turned, _SIGNED_PERMUTATIONS[_SIGNED_PERMUTATIONS[:, k, k] == 1.0])
