"""Superquadrics: implicit function, radial SDF (Eq. 4) with its analytic Jacobian,
inside tests, volume and tessellation.

Conventions
-----------
A superquadric has shape ``(e1, e2)``, scales ``(ax, ay, az)``, a rotation ``R`` whose
columns are its axes, and a translation ``t``. A world point ``x`` has local coordinates
``p = R.T @ (x - t)``. The implicit function is Eq. (3)::

    f(p) = ((|px|/ax)^(2/e2) + (|py|/ay)^(2/e2))^(e2/e1) + (|pz|/az)^(2/e1)

and the signed radial distance is Eq. (4)::

    phi(x) = (1 - f(p)^(-e1/2)) * |p| = |p| - r(p),   r(p) = |p| * f(p)^(-e1/2)

``r(p)`` is the distance from the centre to the surface along the ray through ``p``; it is
homogeneous of degree 0 in ``p``, which is what makes the centre (0 * inf) and far points
(overflow of the powers) safe once everything is computed in log space.

The radial distance is exact on the surface but not Euclidean inside: in the corner
directions of a box-like superquadric it overestimates the depth by up to ~1.7x.
"""

from __future__ import annotations

import functools

import numpy as np
from scipy.special import betaln

from . import sqkernels

#: Shape exponents are kept in this range; outside it the powers over/underflow and
#: the fit becomes ill-conditioned (Marching-Primitives' bounds [0, 2] blow up).
EPS_MIN, EPS_MAX = 0.1, 1.9
#: Coordinates are clamped away from zero by this much so every log is finite.
_TINY = 1e-12

#: Parameter order of the Jacobian columns.
JAC_PARAMS = ("e1", "e2", "log_ax", "log_ay", "log_az", "wx", "wy", "wz", "tx", "ty", "tz")


def clamp_shape(shape: np.ndarray) -> np.ndarray:
    """Clamp shape exponents to the safe range ``[EPS_MIN, EPS_MAX]``."""
    return np.clip(np.asarray(shape, dtype=np.float64), EPS_MIN, EPS_MAX)


def to_local(points: np.ndarray, rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """World points ``(n, 3)`` to the primitive's frame: ``p = R.T (x - t)``."""
    return (np.asarray(points, dtype=np.float64) - translation) @ rotation


def _log_terms(p: np.ndarray, shape, scale):
    """Log-space pieces of f shared by the SDF and its Jacobian."""
    e1, e2 = float(shape[0]), float(shape[1])
    ap = np.maximum(np.abs(p), _TINY)
    la = np.log(ap)
    lu = la - np.log(np.asarray(scale, dtype=np.float64))
    A = (2.0 / e2) * lu[:, 0]
    B = (2.0 / e2) * lu[:, 1]
    C = (2.0 / e1) * lu[:, 2]
    Q = np.logaddexp(A, B)
    T = (e2 / e1) * Q
    L = np.logaddexp(T, C)  # ln f
    norm = np.sqrt(np.sum(ap * ap, axis=1))
    return e1, e2, la, A, B, C, Q, T, L, norm


def log_implicit(p_local: np.ndarray, shape, scale) -> np.ndarray:
    """``ln f`` of Eq. (3) at local points ``(n, 3)``; ``<= 0`` means inside."""
    return _log_terms(np.atleast_2d(p_local), shape, scale)[8]


def radial_sdf_local(p_local: np.ndarray, shape, scale) -> np.ndarray:
    """Radial SDF (Eq. 4) at local points ``(n, 3)``; finite everywhere."""
    e1, _, _, _, _, _, _, _, L, norm = _log_terms(np.atleast_2d(p_local), shape, scale)
    r = np.exp(np.log(norm) - 0.5 * e1 * L)
    return norm - r


def _args(points, shape, scale, rotation, translation):
    """The compiled kernels' arguments: contiguous float64 arrays, log scales."""
    return (np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3),
            float(shape[0]), float(shape[1]),
            np.log(np.asarray(scale, dtype=np.float64)),
            np.ascontiguousarray(rotation, dtype=np.float64),
            np.ascontiguousarray(translation, dtype=np.float64))


def radial_sdf(points: np.ndarray, shape, scale, rotation, translation) -> np.ndarray:
    """Radial SDF (Eq. 4) of world points ``(n, 3)``; negative inside.

    Compiled (:mod:`lightsq.geometry.sqkernels`); :func:`radial_sdf_numpy` is the
    array formulation it follows.

    Returns
    -------
    phi : (n,) float64
    """
    return sqkernels.radial_sdf(*_args(points, shape, scale, rotation, translation))


def radial_sdf_jacobian(points: np.ndarray, shape, scale, rotation, translation):
    """Radial SDF and its analytic Jacobian (compiled; reference
    :func:`radial_sdf_jacobian_numpy`).

    The Jacobian columns follow :data:`JAC_PARAMS`: the two shape exponents, the log
    scales, a rotation increment ``w`` applied on the right (``R' = R expm([w]x)``) and the
    translation.

    Returns
    -------
    phi : (n,) float64
    jac : (n, 11) float64
    """
    return sqkernels.radial_sdf_jacobian(*_args(points, shape, scale, rotation, translation))


def inside(points: np.ndarray, shape, scale, rotation, translation) -> np.ndarray:
    """Boolean ``(n,)``: ``f(R^T (x - t)) <= 1``."""
    return sqkernels.log_implicit(*_args(points, shape, scale, rotation, translation)) <= 0.0


def radial_sdf_numpy(points: np.ndarray, shape, scale, rotation, translation) -> np.ndarray:
    """Array reference of :func:`radial_sdf`."""
    return radial_sdf_local(to_local(points, rotation, translation), shape, scale)


def radial_sdf_jacobian_numpy(points: np.ndarray, shape, scale, rotation, translation):
    """Array reference of :func:`radial_sdf_jacobian` (the derivation in its notation)."""
    p = to_local(points, rotation, translation)
    e1, e2, la, A, B, C, Q, T, L, norm = _log_terms(p, shape, scale)
    lnorm = np.log(norm)
    r = np.exp(lnorm - 0.5 * e1 * L)
    phi = norm - r

    sT = np.exp(T - L)
    sC = np.exp(C - L)
    qA = np.exp(A - Q)
    qB = np.exp(B - Q)

    jac = np.empty((p.shape[0], 11))
    # d phi / d e1 and d e2 (derivation in the module docstring's notation).
    jac[:, 0] = 0.5 * r * (L - sT * T - sC * C)
    jac[:, 1] = 0.5 * r * sT * (Q - qA * A - qB * B)
    # d phi / d ln a: -r times the share of each term in f.
    jac[:, 2] = -r * sT * qA
    jac[:, 3] = -r * sT * qB
    jac[:, 4] = -r * sC

    # d phi / d p = p/|p| - r (p/|p|^2 - G), G_i = d(ln f)/dp_i * e1/2, computed as
    # sign * exp(log) so that tiny coordinates give 0 instead of 0/0.
    sgn = np.where(p < 0, -1.0, 1.0)
    G = np.empty_like(p)
    G[:, 0] = sgn[:, 0] * np.exp(T - L + A - Q - la[:, 0])
    G[:, 1] = sgn[:, 1] * np.exp(T - L + B - Q - la[:, 1])
    G[:, 2] = sgn[:, 2] * np.exp(C - L - la[:, 2])
    pn = p / norm[:, None]
    gp = pn - r[:, None] * (pn / norm[:, None] - G)
    # p = expm(-[w]x) R^T (x - t) ~ p + p x w: d phi/d w = g x p.
    jac[:, 5:8] = np.cross(gp, p)
    jac[:, 8:11] = -gp @ np.asarray(rotation, dtype=np.float64).T
    return phi, jac


def volume(shape, scale) -> float:
    """Closed-form volume, ``2 ax ay az e1 e2 B(e1/2 + 1, e1) B(e2/2, e2/2)``."""
    e1, e2 = float(shape[0]), float(shape[1])
    logb = betaln(e1 / 2 + 1, e1) + betaln(e2 / 2, e2 / 2)
    return float(2.0 * np.prod(scale) * e1 * e2 * np.exp(logb))


def surface_area(shape, scale, n_lat: int = 48, n_lon: int = 96) -> float:
    """Surface area of the superquadric, from its tessellation (no closed form exists).

    The inscribed triangles converge from below; at the default resolution the area is
    within 0.1 % of the sphere's exact value and of a 400-ring tessellation from box-like
    to star-like shapes.
    """
    v, f = tessellate(shape, scale, np.eye(3), np.zeros(3), n_lat, n_lon)
    e = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    return float(0.5 * np.sum(np.linalg.norm(e, axis=1)))


def rotation_from_increment(rotation: np.ndarray, w: np.ndarray) -> np.ndarray:
    """``R expm([w]x)`` by Rodrigues' formula, re-orthonormalised."""
    theta = float(np.linalg.norm(w))
    if theta < 1e-14:
        return np.asarray(rotation, dtype=np.float64)
    k = np.asarray(w, dtype=np.float64) / theta
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    dR = np.eye(3) + np.sin(theta) * K + (1 - np.cos(theta)) * (K @ K)
    u, _, vt = np.linalg.svd(rotation @ dR)
    out = u @ vt
    if np.linalg.det(out) < 0:
        out = u @ np.diag([1.0, 1.0, -1.0]) @ vt
    return out


def _spow(base: np.ndarray, e: float) -> np.ndarray:
    return np.sign(base) * np.abs(base) ** e


def tessellate(shape, scale, rotation, translation, n_lat: int = 24, n_lon: int = 48):
    """Closed triangle mesh of the superquadric surface, in world coordinates.

    Uses the signed-power parametrisation with single vertices at the poles, so the mesh
    is watertight.

    Returns
    -------
    vertices : (v, 3) float64
    faces : (f, 3) int64, counter-clockwise seen from outside
    """
    e1, e2 = float(shape[0]), float(shape[1])
    ax, ay, az = (float(s) for s in scale)
    eta = np.linspace(-np.pi / 2, np.pi / 2, n_lat + 1)[1:-1]
    om = np.linspace(-np.pi, np.pi, n_lon, endpoint=False)
    E, O = np.meshgrid(eta, om, indexing="ij")
    ce, se = _spow(np.cos(E), e1), _spow(np.sin(E), e1)
    x = ax * ce * _spow(np.cos(O), e2)
    y = ay * ce * _spow(np.sin(O), e2)
    z = az * se
    ring = np.stack([x, y, z], axis=-1).reshape(-1, 3)
    verts = np.vstack([[0.0, 0.0, -az], ring, [0.0, 0.0, az]])
    world = verts @ np.asarray(rotation, dtype=np.float64).T + np.asarray(translation)
    return world, _faces(n_lat, n_lon)


@functools.lru_cache(maxsize=8)
def _faces(n_lat: int, n_lon: int) -> np.ndarray:
    """The (read-only) triangles of :func:`tessellate`: they depend on the resolution only."""
    south, north = 0, 1 + (n_lat - 1) * n_lon

    def vid(i, j):
        return 1 + i * n_lon + (j % n_lon)

    faces = []
    j = np.arange(n_lon)
    faces.append(np.stack([np.full(n_lon, south), vid(0, j + 1), vid(0, j)], 1))
    for i in range(n_lat - 2):
        a, b = vid(i, j), vid(i, j + 1)
        c, d = vid(i + 1, j), vid(i + 1, j + 1)
        faces.append(np.stack([a, b, d], 1))
        faces.append(np.stack([a, d, c], 1))
    last = n_lat - 2
    faces.append(np.stack([vid(last, j), vid(last, j + 1), np.full(n_lon, north)], 1))
    faces = np.concatenate(faces).astype(np.int64)
    faces.flags.writeable = False
    return faces
