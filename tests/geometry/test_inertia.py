"""Superquadric mass properties: known answers, Monte Carlo, the parallel-axis theorem."""

import numpy as np
import pytest

from lightsq.geometry import superquadric as sq
from lightsq.geometry.inertia import MassProperties, combine, primitive_mass, second_moments


def test_the_unit_sphere():
    volume, moments = second_moments([1.0, 1.0], [1.0, 1.0, 1.0])
    assert volume == pytest.approx(4 * np.pi / 3)
    np.testing.assert_allclose(moments, 4 * np.pi / 15)  # ∫x² dV = V r²/5


def test_a_near_box_approaches_the_box():
    a = np.array([0.5, 1.0, 2.0])
    volume, moments = second_moments([0.1, 0.1], a)
    box = 8 * np.prod(a)
    assert volume == pytest.approx(box, rel=0.03)
    np.testing.assert_allclose(moments, box * a ** 2 / 3, rtol=0.06)


@pytest.mark.parametrize("shape", [(0.4, 1.6), (1.5, 0.3), (1.9, 1.9)])
def test_moments_match_monte_carlo(shape):
    rng = np.random.default_rng(0)
    a = np.array([0.6, 1.1, 1.7])
    points = rng.uniform(-1, 1, (400_000, 3)) * a
    inside = points[sq.inside(points, shape, a, np.eye(3), np.zeros(3))]
    box = 8 * np.prod(a)
    volume, moments = second_moments(shape, a)
    assert volume == pytest.approx(box * len(inside) / len(points), rel=0.01)
    np.testing.assert_allclose(moments, box * (inside ** 2).sum(axis=0) / len(points), rtol=0.02)
    assert volume == pytest.approx(sq.volume(shape, a))


def test_rotating_a_primitive_rotates_its_inertia():
    shape, a, t = (0.7, 1.2), (0.5, 1.0, 1.5), np.array([1.0, -2.0, 0.5])
    angle = 0.6
    R = np.array([[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0], [0, 0, 1]])
    base = primitive_mass(shape, a, np.eye(3), t, 700.0)
    turned = primitive_mass(shape, a, R, t, 700.0)
    assert turned.mass == pytest.approx(base.mass)
    np.testing.assert_allclose(turned.inertia, R @ base.inertia @ R.T, atol=1e-12)


def test_two_spheres_combine_by_the_parallel_axis_theorem():
    m, r, d = 2.0, 0.5, 3.0
    sphere = 0.4 * m * r * r * np.eye(3)
    body = combine([MassProperties(m, np.array([-d / 2, 0, 0]), sphere),
                    MassProperties(m, np.array([d / 2, 0, 0]), sphere)])
    assert body.mass == 2 * m
    np.testing.assert_allclose(body.center, 0, atol=1e-15)
    np.testing.assert_allclose(np.diag(body.inertia), [2 * 0.4 * m * r * r,
                                                       2 * (0.4 * m * r * r + m * (d / 2) ** 2),
                                                       2 * (0.4 * m * r * r + m * (d / 2) ** 2)])
    assert abs(body.inertia - np.diag(np.diag(body.inertia))).max() < 1e-12
