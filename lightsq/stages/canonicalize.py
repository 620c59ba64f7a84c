"""canonicalize: turn the mesh so the axis-aligned stages see its parts squarely; orient:
give the voxel frame that rotation back.

Slice planes, the convex split's cuts and the grid are axis-aligned, so without this a
shape's result depends on how it happens to be turned in its file. ``canonicalize`` picks a
rotation ``R`` (:mod:`lightsq.geometry.orientation`) and hands voxelize the mesh in the
canonical axes (vertices ``x R``); ``orient`` puts ``R`` into the frame voxelize made
there, so every output (files, metrics, the viewer) stays in the input's coordinates.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from ..geometry import orientation
from ..io.mesh import Mesh
from ..pipeline import Stage
from ..primitives import Frame
from . import keys

log = logging.getLogger("lightsq")


def _turned(mesh: Mesh, R: np.ndarray) -> dict:
    R = np.asarray(R, dtype=np.float64)
    turned = mesh if np.array_equal(R, np.eye(3)) else Mesh(mesh.vertices @ R, mesh.faces)
    return {keys.CANONICAL_MESH.name: turned, keys.ORIENTATION.name: R}


class _Canonicalize(Stage):
    inputs = (keys.MESH,)
    outputs = (keys.CANONICAL_MESH, keys.ORIENTATION)


@dataclass(frozen=True)
class KeepInput(_Canonicalize):
    """The input's own axes (``stage/canonicalize=none``)."""

    version = 1

    def __call__(self, mesh):
        return _turned(mesh, np.eye(3))


@dataclass(frozen=True)
class PrincipalAxes(_Canonicalize):
    """The surface's principal axes, ordered and signed closest to the input's
    (:func:`~lightsq.geometry.orientation.nearest_to_input`). Always turns, even an
    upright asset, and is arbitrary where variances tie (a cube, a sphere)."""

    version = 1

    def __call__(self, mesh):
        return _turned(mesh, orientation.nearest_to_input(orientation.pca_axes(mesh.vertices, mesh.faces)))


@dataclass(frozen=True)
class MinimumBox(_Canonicalize):
    """The axes of a near-minimum-volume bounding box, keeping the input's axes, then its
    up axis, when that is nearly as good; a shape of revolution's own axis
    (:func:`~lightsq.geometry.orientation.min_box_rotation`)."""

    # 2: the axis of a shape of revolution
    version = 2

    keep: float = 0.1
    tie: float = 0.001
    keep_angle: float = 10.0
    min_gain: float = 0.03
    max_normals: int = 64
    revolution: float = 1.2
    revolution_gain: float = 0.02

    def __call__(self, mesh):
        R, rule = orientation.min_box_rotation(mesh.vertices, mesh.faces, self.keep, self.tie,
                                               self.keep_angle, self.min_gain,
                                               int(self.max_normals), self.revolution,
                                               self.revolution_gain)
        angle = float(np.degrees(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0))))
        log.info("canonicalize: %s axes (turned %.1f degrees)", rule, angle)
        return _turned(mesh, R)


@dataclass(frozen=True)
class Orient(Stage):
    """The frame voxelize made in the canonical axes, turned back to the input's:
    ``world = R (c + s p) = R c + s R p``."""

    inputs = (keys.CANONICAL_FRAME, keys.ORIENTATION)
    outputs = (keys.FRAME,)
    version = 1

    def __call__(self, canonical_frame, orientation):
        R = np.asarray(orientation, dtype=np.float64)
        center = R @ np.asarray(canonical_frame.center, dtype=np.float64)
        rotation = R @ canonical_frame.R
        frame = Frame(center=tuple(float(c) for c in center), scale=float(canonical_frame.scale),
                      rotation=tuple(tuple(float(v) for v in row) for row in rotation))
        return {keys.FRAME.name: frame}
