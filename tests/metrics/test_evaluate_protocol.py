"""evaluate(): the whole protocol on a sphere and its one-primitive abstraction."""

from __future__ import annotations

import numpy as np
import open3d as o3d
import pytest

from lightsq.geometry.grid import Grid
from lightsq.io import Mesh
from lightsq.metrics import evaluate
from lightsq.primitives import Frame, Primitive


def _scene(offset, size):
    """A sphere of radius ``size`` at ``offset`` (input coordinates), its normalization
    frame (sphere radius 0.9 there) and its analytic interior on a 48^3 grid."""
    m = o3d.geometry.TriangleMesh.create_sphere(radius=size, resolution=40)
    mesh = Mesh(np.asarray(m.vertices) + offset, np.asarray(m.triangles).astype(np.int64))
    frame = Frame(center=tuple(offset), scale=size / 0.9)
    grid = Grid(48)
    inside = (np.linalg.norm(grid.centers(), axis=1) <= 0.9).reshape(grid.shape)
    return mesh, frame, grid, inside


def _sphere(r, centre=(0.0, 0.0, 0.0)):
    return Primitive.make(0, (1.0, 1.0), (r, r, r), np.eye(3), centre)


def test_evaluate_matching_sphere():
    mesh, frame, grid, inside = _scene(np.array([5.0, -2.0, 1.0]), 3.0)
    out = evaluate(mesh, inside, [_sphere(0.9)], frame, grid)
    assert set(out) == {"N", "iou", "overlap_rate", "cd", "emd"}
    assert type(out["N"]) is int and out["N"] == 1
    assert all(type(out[k]) is float for k in ("iou", "overlap_rate", "cd", "emd"))
    assert out["iou"] == pytest.approx(1.0, abs=1e-3)
    assert out["overlap_rate"] == 1.0
    # In the evaluation frame the sphere has radius 1; only sampling noise remains.
    assert out["cd"] < 0.05
    assert out["emd"] < 0.12  # 2,000 points on a sphere of area 4π: ~0.08 from sampling alone
    # Deterministic for a given seed.
    assert evaluate(mesh, inside, [_sphere(0.9)], frame, grid) == out

    # The same scene scaled by 10 and moved: CD and EMD are measured in the evaluation
    # frame (bbox centred, longest side 2), so they do not change.
    mesh2, frame2, _, _ = _scene(np.array([-40.0, 7.0, 300.0]), 30.0)
    out2 = evaluate(mesh2, inside, [_sphere(0.9)], frame2, grid)
    assert out2["cd"] == pytest.approx(out["cd"], rel=1e-6)
    assert out2["emd"] == pytest.approx(out["emd"], rel=1e-6)


def test_evaluate_smaller_sphere():
    mesh, frame, grid, inside = _scene(np.array([0.0, 1.0, 0.0]), 2.0)
    out = evaluate(mesh, inside, [_sphere(0.45, (0.0, 0.0, 0.0))], frame, grid)
    assert out["iou"] == pytest.approx(1 / 8, abs=0.01)
    # Radius 1 vs 0.5 in the evaluation frame: every point is ~0.5 from the other set.
    assert out["cd"] == pytest.approx(2 * 0.5, abs=0.04)
    assert out["emd"] == pytest.approx(0.5, abs=0.03)


def test_evaluate_without_primitives():
    mesh, frame, grid, inside = _scene(np.zeros(3), 1.0)
    out = evaluate(mesh, inside, [], frame, grid)
    assert out["N"] == 0 and out["iou"] == 0.0 and out["cd"] == float("inf")
