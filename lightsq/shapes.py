"""Procedural shapes with known parts: unions of superquadrics, marching-cubed into meshes.

Used for the packaged sample mesh, the tests and the structure benchmark. A point belongs
to the part whose own SDF is smallest there.
"""

from __future__ import annotations

import numpy as np
from skimage.measure import marching_cubes

from .geometry import superquadric as sq


def part(shape, scale, translation, rotation=None):
    """A part as ``(shape, scale, rotation, translation)`` arrays."""
    R = np.eye(3) if rotation is None else np.asarray(rotation, dtype=np.float64)
    return (np.asarray(shape, float), np.asarray(scale, float), R, np.asarray(translation, float))


def turn(parts, rotation):
    """The parts turned about the origin by ``rotation`` ``(3, 3)`` (a posed copy)."""
    Q = np.asarray(rotation, dtype=np.float64)
    return [(e, a, Q @ R, Q @ t) for e, a, R, t in parts]


def union_sdf(points: np.ndarray, parts) -> np.ndarray:
    """Minimum over the parts' radial SDFs at ``points`` ``(n, 3)``; ``(n, k)`` per part too."""
    per = np.stack([sq.radial_sdf(points, *p) for p in parts], axis=1)
    return per.min(axis=1), per


def union_mesh(parts, resolution: int = 96, pad: float = 0.1):
    """Triangle mesh of the union's zero level set.

    Returns
    -------
    vertices : (n, 3) float64
    faces : (m, 3) int64, outward-facing
    """
    lo = np.min([p[3] - np.abs(p[2]) @ p[1] for p in parts], axis=0) - pad
    hi = np.max([p[3] + np.abs(p[2]) @ p[1] for p in parts], axis=0) + pad
    step = float(np.max(hi - lo)) / (resolution - 1)
    axes = [np.arange(lo[d], hi[d] + step, step) for d in range(3)]
    X, Y, Z = np.meshgrid(*axes, indexing="ij")
    pts = np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)
    vals = union_sdf(pts, parts)[0].reshape(X.shape)
    verts, faces, _, _ = marching_cubes(vals, level=0.0, spacing=(step, step, step))
    # skimage orients faces towards increasing values (outside), i.e. outward already.
    return verts + lo, faces[:, ::-1].astype(np.int64)


def snowman():
    """Three stacked spheres and a box hat."""
    return [part([1, 1], [0.5, 0.5, 0.5], [0, 0, -0.45]),
            part([1, 1], [0.36, 0.36, 0.36], [0, 0, 0.28]),
            part([1, 1], [0.24, 0.24, 0.24], [0, 0, 0.78]),
            part([0.2, 0.2], [0.2, 0.2, 0.1], [0, 0, 1.05])]


def table():
    """A rounded top and four legs."""
    legs = [part([0.3, 1.0], [0.07, 0.07, 0.4], [sx * 0.6, sy * 0.35, -0.45])
            for sx in (-1, 1) for sy in (-1, 1)]
    return [part([0.2, 0.3], [0.8, 0.5, 0.08], [0, 0, 0.0])] + legs


def figure():
    """A capsule figure: body, head, two arms, two legs (the packaged sample)."""
    return [part([0.8, 1.0], [0.28, 0.2, 0.42], [0, 0, 0.1]),
            part([1.0, 1.0], [0.2, 0.2, 0.2], [0, 0, 0.68]),
            part([0.6, 1.0], [0.08, 0.08, 0.32], [-0.34, 0, 0.12]),
            part([0.6, 1.0], [0.08, 0.08, 0.32], [0.34, 0, 0.12]),
            part([0.6, 1.0], [0.1, 0.1, 0.36], [-0.14, 0, -0.62]),
            part([0.6, 1.0], [0.1, 0.1, 0.36], [0.14, 0, -0.62])]


def l_bracket():
    """A long base and a shorter upright arm standing on its end.

    The arms differ in length on purpose: the corner block belongs to the base (it lies
    inside the base box only), and with equal arms cutting it off either arm would be
    equally right, which would make the known parts a coin flip.
    """
    return [part([0.2, 0.2], [0.6, 0.25, 0.15], [0, 0, -0.45]),
            part([0.2, 0.2], [0.15, 0.25, 0.3], [-0.45, 0, 0.0])]


def dumbbell():
    """Two spheres joined by a bar along x."""
    return [part([1, 1], [0.35, 0.35, 0.35], [-0.6, 0, 0]),
            part([1, 1], [0.35, 0.35, 0.35], [0.6, 0, 0]),
            part([1, 1], [0.45, 0.1, 0.1], [0, 0, 0])]


def mug():
    """A round body with flat ends and a handle of three bars."""
    return [part([0.1, 1.0], [0.4, 0.4, 0.5], [0, 0, 0]),
            part([0.3, 0.3], [0.2, 0.07, 0.06], [0.55, 0, 0.32]),
            part([0.3, 0.3], [0.06, 0.07, 0.3], [0.7, 0, 0]),
            part([0.3, 0.3], [0.2, 0.07, 0.06], [0.55, 0, -0.32])]


SHAPES = {"snowman": snowman, "table": table, "figure": figure, "l_bracket": l_bracket,
          "dumbbell": dumbbell, "mug": mug}
