"""Typed records for the results: primitives and the normalization frame.

They mirror the ``lightsq/primitives@2`` JSON format field by field.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

STAGES = ("block", "regrow", "fill", "multiscale")
CATEGORIES = ("main", "connector", "offcut")


IDENTITY = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


@dataclass(frozen=True)
class Frame:
    """Normalization: ``world = center + scale * R p`` for a normalized point ``p``.

    ``rotation`` ``R`` (rows listed) turns the canonical axes the grid was laid along
    (``lightsq.stages.canonicalize``) back to the input's; its columns are those axes in
    the input's coordinates. It is the identity when the input was not turned.
    """

    center: tuple[float, float, float]
    scale: float
    rotation: tuple[tuple[float, float, float], ...] = IDENTITY

    @property
    def R(self) -> np.ndarray:
        return np.asarray(self.rotation, dtype=np.float64)

    def record(self) -> dict:
        """The JSON form, as in ``primitives.json`` and the glTF scenes' ``extras``."""
        return {"center": [float(c) for c in self.center], "scale": float(self.scale),
                "rotation": [[float(v) for v in row] for row in self.rotation]}

    def to_world(self, p: np.ndarray) -> np.ndarray:
        """Normalized points ``(..., 3)`` to the input's coordinates."""
        return np.asarray(self.center) + self.scale * (np.asarray(p, dtype=np.float64) @ self.R.T)

    def to_normalized(self, x: np.ndarray) -> np.ndarray:
        """Input points ``(..., 3)`` to the normalized frame."""
        return ((np.asarray(x, dtype=np.float64) - np.asarray(self.center)) @ self.R) / self.scale


@dataclass(frozen=True)
class Primitive:
    """One superquadric in the normalized frame.

    A point ``p`` is inside when ``f(R^T (p - t)) <= 1``; the columns of ``rotation`` are
    the primitive's axes.
    """

    id: int
    shape: tuple[float, float]
    scale: tuple[float, float, float]
    rotation: tuple[tuple[float, float, float], ...]
    translation: tuple[float, float, float]
    stage: str = "fill"
    category: str = "main"

    @staticmethod
    def make(id, shape, scale, rotation, translation, stage="fill", category="main"):
        """Build from array-likes (stores plain float tuples)."""
        return Primitive(
            id=int(id),
            shape=tuple(float(v) for v in np.ravel(shape)),
            scale=tuple(float(v) for v in np.ravel(scale)),
            rotation=tuple(tuple(float(v) for v in row) for row in np.asarray(rotation).reshape(3, 3)),
            translation=tuple(float(v) for v in np.ravel(translation)),
            stage=stage,
            category=category,
        )

    @property
    def R(self) -> np.ndarray:
        return np.asarray(self.rotation, dtype=np.float64)

    @property
    def t(self) -> np.ndarray:
        return np.asarray(self.translation, dtype=np.float64)

    @property
    def a(self) -> np.ndarray:
        return np.asarray(self.scale, dtype=np.float64)

    @property
    def eps(self) -> np.ndarray:
        return np.asarray(self.shape, dtype=np.float64)

    def params(self) -> tuple:
        """``(shape, scale, rotation, translation)`` arrays for the geometry functions."""
        return self.eps, self.a, self.R, self.t


@dataclass(frozen=True)
class Abstraction:
    """A set of primitives with the frame that maps them to the input's coordinates."""

    frame: Frame
    primitives: tuple[Primitive, ...]
