"""Mass properties of superquadrics and of rigid bodies made of them.

A superquadric's volume and second moments have closed forms in Beta functions (Jaklič,
Leonardis and Solina, *Segmentation and Recovery of Superquadrics*, 2000, §2.5), with
the exponents of Eq. (3) (``e1`` along the local z axis, ``e2`` across it)::

    V      = 2 ax ay az e1 e2 B(e1/2 + 1, e1) B(e2/2, e2/2)
    ∫x² dV = ½ ax³ ay az e1 e2 B(3 e2/2, e2/2) B(e1/2, 2 e1 + 1)      (y: ay² for ax²)
    ∫z² dV = 2 ax ay az³ e1 e2 B(e2/2, e2/2 + 1) B(3 e1/2, e1 + 1)

A body's mass, centre of mass and inertia tensor combine its primitives' by summing
their second-moment tensors about the common centre (parallel-axis theorem). Where
primitives overlap, the overlap is counted once per primitive: the body is heavier than
their union by about the overlap rate (``OR`` in ``metrics.json``, ~1 % for the
``lightsq`` pipeline, but ~2.7x for ``mps``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import betaln


@dataclass(frozen=True)
class MassProperties:
    """``mass`` (kg), ``center`` ``(3,)`` and ``inertia`` ``(3, 3)`` about the centre, in the
    coordinates the parts were given in."""

    mass: float
    center: np.ndarray
    inertia: np.ndarray


def second_moments(shape, scale) -> tuple[float, np.ndarray]:
    """Volume and ``(∫x² dV, ∫y² dV, ∫z² dV)`` of a superquadric in its own frame.

    Parameters
    ----------
    shape : (2,) float
        ``(e1, e2)``.
    scale : (3,) float
        ``(ax, ay, az)``.

    Returns
    -------
    volume : float
    moments : (3,) float64
    """
    e1, e2 = float(shape[0]), float(shape[1])
    ax, ay, az = (float(s) for s in scale)
    base = ax * ay * az * e1 * e2
    volume = 2.0 * base * np.exp(betaln(e1 / 2 + 1, e1) + betaln(e2 / 2, e2 / 2))
    across = 0.5 * base * np.exp(betaln(1.5 * e2, e2 / 2) + betaln(e1 / 2, 2 * e1 + 1))
    along = 2.0 * base * np.exp(betaln(e2 / 2, e2 / 2 + 1) + betaln(1.5 * e1, e1 + 1))
    return float(volume), np.array([across * ax * ax, across * ay * ay, along * az * az])


def primitive_mass(shape, scale, rotation, translation, density: float) -> MassProperties:
    """Mass properties of one solid superquadric of uniform ``density``.

    ``rotation`` ``(3, 3)`` has the primitive's axes as columns; ``translation`` ``(3,)``
    is its centre, which is its centre of mass (it is symmetric about it).
    """
    volume, moments = second_moments(shape, scale)
    R = np.asarray(rotation, dtype=np.float64)
    local = density * np.diag(moments)
    return MassProperties(density * volume, np.asarray(translation, dtype=np.float64),
                          _inertia(R @ local @ R.T))


def combine(parts) -> MassProperties:
    """One rigid body from several :class:`MassProperties` (overlaps counted per part)."""
    parts = list(parts)
    mass = sum(p.mass for p in parts)
    center = sum(p.mass * p.center for p in parts) / mass
    # Back to second-moment tensors, shifted to the common centre, summed.
    moments = sum(_moments(p.inertia) + p.mass * np.outer(p.center - center, p.center - center)
                  for p in parts)
    return MassProperties(float(mass), center, _inertia(moments))


def _inertia(moments: np.ndarray) -> np.ndarray:
    """Inertia tensor from the second-moment tensor ``∫ρ x xᵀ dV``: ``tr(S) I - S``."""
    return np.trace(moments) * np.eye(3) - moments


def _moments(inertia: np.ndarray) -> np.ndarray:
    """Inverse of :func:`_inertia` (``S = tr(I)/2 I - I``)."""
    return 0.5 * np.trace(inertia) * np.eye(3) - inertia
