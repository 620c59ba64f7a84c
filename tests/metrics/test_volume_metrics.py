"""Voxel IoU, coverage counts and overlap rate."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from lightsq.geometry import superquadric
from lightsq.geometry.grid import Grid
from lightsq.metrics import coverage_counts, overlap_rate, voxel_iou

from lightsq.primitives import Primitive


def _sphere(r, centre=(0.0, 0.0, 0.0), id=0):
    return Primitive.make(id, (1.0, 1.0), (r, r, r), np.eye(3), centre)


def _ball(grid, r, centre=(0.0, 0.0, 0.0)):
    x = grid.centers() - np.asarray(centre)
    return (np.linalg.norm(x, axis=1) <= r).reshape(grid.shape)


def test_iou_of_a_sphere_with_its_voxelization():
    grid = Grid(40)
    inside = _ball(grid, 0.6, (0.1, -0.2, 0.05))
    assert voxel_iou(inside, [_sphere(0.6, (0.1, -0.2, 0.05))], grid) == pytest.approx(1.0, abs=1e-3)
    # A half-size sphere covers an eighth of the volume, all of it inside.
    assert voxel_iou(inside, [_sphere(0.3, (0.1, -0.2, 0.05))], grid) == pytest.approx(1 / 8, abs=0.01)
    assert voxel_iou(inside, [], grid) == 0.0
    assert voxel_iou(inside, [_sphere(0.2, (0.8, 0.8, 0.8))], grid) == 0.0


def test_iou_rejects_a_mask_of_the_wrong_shape():
    with pytest.raises(ValueError, match="shape"):
        voxel_iou(np.zeros((10, 10, 10), bool), [_sphere(0.5)], Grid(20))


def test_coverage_on_sub_boxes_equals_brute_force():
    """Each primitive is evaluated on its own bounding box only; nothing may be cut off."""
    grid = Grid(32)
    rng = np.random.default_rng(3)
    prims = [Primitive.make(i, rng.uniform(0.2, 1.8, 2), rng.uniform(0.1, 0.6, 3),
                            Rotation.random(random_state=i).as_matrix(), rng.uniform(-0.8, 0.8, 3))
             for i in range(6)]
    prims.append(_sphere(0.3, (1.1, 0.0, 0.0), id=9))  # partly outside the grid
    prims.append(_sphere(0.1, (3.0, 0.0, 0.0), id=10))  # wholly outside
    counts = coverage_counts(prims, grid)
    brute = sum(superquadric.inside(grid.centers(), *p.params()).astype(int) for p in prims)
    np.testing.assert_array_equal(counts, brute.reshape(grid.shape))
    assert counts.max() >= 2  # the random set does overlap somewhere


def test_overlap_rate():
    grid = Grid(30)
    a = _sphere(0.4, (-0.5, 0.0, 0.0))
    assert overlap_rate(coverage_counts([a, a], grid)) == 2.0
    assert overlap_rate(coverage_counts([a, _sphere(0.4, (0.5, 0.0, 0.0), 1)], grid)) == 1.0
    half = overlap_rate(coverage_counts([a, _sphere(0.4, (-0.3, 0.0, 0.0), 1)], grid))
    assert 1.0 < half < 2.0
    assert overlap_rate(np.zeros(grid.shape, int)) == 1.0
