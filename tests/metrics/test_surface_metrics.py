"""Visible-surface sampling, Chamfer distance and EMD."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import open3d as o3d
import pytest
from scipy.optimize import linear_sum_assignment
from scipy.spatial.distance import cdist

from lightsq.metrics import (
    chamfer_distance,
    earth_movers_distance,
    fibonacci_directions,
    surface,
    visible_surface_points,
)


def _sphere_points(n, r, seed):
    x = np.random.default_rng(seed).normal(size=(n, 3))
    return r * x / np.linalg.norm(x, axis=1, keepdims=True)


def _box(lo, hi):
    m = o3d.geometry.TriangleMesh.create_box(*(np.subtract(hi, lo)))
    m.translate(lo)
    return np.asarray(m.vertices), np.asarray(m.triangles)


def test_fibonacci_directions_cover_the_sphere():
    d = fibonacci_directions(100)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0)
    assert np.abs(d.mean(axis=0)).max() < 0.02
    # Evenly spread: every direction has a neighbour, none has a twin.
    dots = d @ d.T - 2 * np.eye(100)
    assert 0.9 < dots.max() < 0.99


def test_chamfer():
    a = _sphere_points(20000, 1.0, 0)
    assert chamfer_distance(a, a) == 0.0
    b = _sphere_points(20000, 1.05, 1)
    # Each direction contributes about the radial gap (plus a little tangential spacing).
    assert chamfer_distance(a, b) == pytest.approx(2 * 0.05, rel=0.06)
    assert chamfer_distance(a, b) == pytest.approx(chamfer_distance(b, a))


def test_emd():
    rng = np.random.default_rng(0)
    a = rng.uniform(-1, 1, size=(300, 3))
    assert earth_movers_distance(a, a, n=300) == 0.0
    t = np.array([0.3, -0.4, 1.2])
    assert earth_movers_distance(a, a + t, n=300) == pytest.approx(np.linalg.norm(t), rel=1e-9)
    # A shuffled copy is still at distance 0: the matching is optimal, not by index.
    assert earth_movers_distance(a, a[rng.permutation(300)], n=300) == pytest.approx(0.0, abs=1e-12)
    # Subsampling is seeded.
    b = rng.uniform(-1, 1, size=(500, 3))
    assert earth_movers_distance(a, b, n=200, seed=4) == earth_movers_distance(a, b, n=200, seed=4)


@pytest.mark.parametrize("shift", [0.0, 0.5, 3.0])
def test_emd_is_the_assignment_optimum(shift):
    # The transport solver against an assignment solver: the same optimum, from sets that
    # overlap to sets far apart (where the assignment solver is slowest).
    rng = np.random.default_rng(3)
    a = rng.normal(size=(400, 3))
    b = 0.7 * rng.normal(size=(400, 3)) + shift
    cost = cdist(a, b)
    rows, cols = linear_sum_assignment(cost)
    assert earth_movers_distance(a, b, n=400) == pytest.approx(cost[rows, cols].mean(), rel=1e-12)


@pytest.mark.filterwarnings("ignore:numItermax reached")
def test_emd_refuses_an_unfinished_solve(monkeypatch):
    rng = np.random.default_rng(4)
    a, b = rng.normal(size=(300, 3)), rng.normal(size=(300, 3)) + 1.0
    monkeypatch.setattr(surface, "_EMD_MAX_ITER", 10)
    with pytest.raises(RuntimeError, match="ended without an optimum on 300 points"):
        earth_movers_distance(a, b, n=300)


def test_emd_of_an_empty_set_is_an_error():
    with pytest.raises(ValueError, match="empty"):
        earth_movers_distance(np.zeros((0, 3)), np.ones((5, 3)))


def test_visible_points_of_overlapping_boxes_avoid_the_buried_surface():
    va, fa = _box((0.0, 0.0, 0.0), (2.0, 1.0, 1.0))
    vb, fb = _box((1.0, 0.5, 0.25), (3.0, 1.5, 0.75))
    v, f = np.vstack([va, vb]), np.vstack([fa, fb + len(va)])
    p = visible_surface_points(v, f, n_points=5000, n_views=60, seed=1)
    assert p.shape == (5000, 3)
    eps = 1e-4
    for lo, hi in [((0.0, 0.0, 0.0), (2.0, 1.0, 1.0)), ((1.0, 0.5, 0.25), (3.0, 1.5, 0.75))]:
        strictly_inside = np.all((p > np.add(lo, eps)) & (p < np.subtract(hi, eps)), axis=1)
        assert not strictly_inside.any()
    # Every point is on the surface of one box or the other, and both boxes are seen.
    def on_surface(lo, hi):
        inside = np.all((p >= np.subtract(lo, eps)) & (p <= np.add(hi, eps)), axis=1)
        on_face = np.any(np.isclose(p, lo, atol=eps) | np.isclose(p, hi, atol=eps), axis=1)
        return inside & on_face
    sa, sb = on_surface((0, 0, 0), (2, 1, 1)), on_surface((1, 0.5, 0.25), (3, 1.5, 0.75))
    assert np.all(sa | sb)
    assert sa.sum() > 1000 and sb.sum() > 1000


def test_visible_points_are_deterministic_and_seeded():
    m = o3d.geometry.TriangleMesh.create_sphere(radius=0.5, resolution=10)
    v, f = np.asarray(m.vertices), np.asarray(m.triangles)
    a = visible_surface_points(v, f, n_points=2000, n_views=20, seed=0)
    np.testing.assert_array_equal(a, visible_surface_points(v, f, n_points=2000, n_views=20, seed=0))
    assert not np.array_equal(a, visible_surface_points(v, f, n_points=2000, n_views=20, seed=1))
    r = np.linalg.norm(a, axis=1)
    assert r.max() <= 0.5 + 1e-5 and r.min() > 0.45  # on the (inscribed) polyhedral sphere
    # The whole sphere is seen, not one side of it.
    assert np.all(a.min(axis=0) < -0.4) and np.all(a.max(axis=0) > 0.4)


def test_visible_points_of_nothing_raise():
    with pytest.raises(ValueError, match="no ray hit"):
        visible_surface_points(np.zeros((3, 3)), np.array([[0, 1, 2]]), n_points=10)


def test_the_transport_solver_leaves_optional_backends_alone():
    # A fresh interpreter where "torch" is importable (a stub): POT, imported through
    # transport_solver, must not take it up as a backend, and the environment must be
    # left as it was.
    code = (
        "import os, sys, types\n"
        "sys.modules['torch'] = torch = types.ModuleType('torch')\n"
        "torch.Tensor = type('Tensor', (), {})\n"
        "from lightsq.metrics.surface import transport_solver\n"
        "assert 'ot' not in sys.modules\n"
        "emd2 = transport_solver()\n"
        "assert sys.modules['ot.backend'].torch is False\n"
        "assert not [k for k in os.environ if k.startswith('POT_BACKEND')]\n"
        "import numpy as np\n"
        "print(emd2(np.full(2, 0.5), np.full(2, 0.5), np.array([[0.0, 1.0], [1.0, 0.0]])))\n"
    )
    env = {k: v for k, v in os.environ.items() if not k.startswith("POT_BACKEND")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert out.returncode == 0, out.stderr
    assert float(out.stdout) == 0.0
