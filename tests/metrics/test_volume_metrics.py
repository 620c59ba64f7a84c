"""Voxel IoU, coverage counts and overlap rate."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from lightsq.geometry import superquadric
from lightsq.geometry.grid import Grid
from lightsq.geometry.meshsdf import MeshSDF, signed_distance
from lightsq.metrics import coverage_counts, overlap_rate, voxel_iou
from lightsq.metrics.volume import check_grid_scores, check_interior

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


def _sphere_mesh(r):
    import open3d as o3d

    m = o3d.geometry.TriangleMesh.create_sphere(radius=r, resolution=80)
    return np.asarray(m.vertices), np.asarray(m.triangles)


def _check(v, f, primitives, fit=Grid(100), sign="auto"):
    sdf, _ = signed_distance(v, f, fit, sign=sign)
    return check_grid_scores(sdf, fit, v, f, primitives, 96, sign)


@pytest.mark.parametrize("sign", ["winding", "rays"])
def test_check_grid_measures_the_volumes_not_the_fit_grids_centres(sign):
    v, f = _sphere_mesh(0.5)
    # Volume IoU of concentric balls is (r_small / r_big)^3.
    for r in (0.45, 0.508, 0.55):
        got = _check(v, f, [_sphere(r)], sign=sign)
        assert got["resolution"] == 96 and got["overlap_rate"] == 1.0
        assert got["iou"] == pytest.approx((min(r, 0.5) / max(r, 0.5)) ** 3, abs=0.01), r
    # Two coincident primitives cover every covered centre twice; a far one adds nothing.
    got = _check(v, f, [_sphere(0.5), _sphere(0.5, id=1), _sphere(0.1, (0.9, 0.9, 0.9), 2)],
                 sign=sign)
    assert got["overlap_rate"] == pytest.approx(2.0, abs=0.01)
    assert got["iou"] == pytest.approx(1.0, abs=0.01)


def test_check_interior_asks_the_mesh_only_near_the_surface():
    # What the fit grid's distances settle agrees with asking the mesh at every centre.
    v, f = _sphere_mesh(0.5)
    fit, check = Grid(40), Grid(37)
    sdf, _ = signed_distance(v, f, fit)
    got = check_interior(sdf, fit, v, f, check)
    _, everywhere = MeshSDF(v, f).query(check.centers())
    assert np.array_equal(got.ravel(), everywhere)
    assert got.sum() == pytest.approx(np.pi / 6 / 8 * got.size, rel=0.02)  # the ball's share


def test_check_grid_sees_slack_that_the_fit_grid_cannot():
    # A slab whose faces lie midway between two layers of fit-grid centres (x = +-0.3):
    # its box primitive grown by 0.45 of a fit voxel across the slab covers no more fit
    # centres there (and more at its rounded edges), so it scores no lower on the fit grid;
    # the check grid's centres at x = +-0.302 fall in that slack.
    import open3d as o3d

    m = o3d.geometry.TriangleMesh.create_box(0.6, 1.2, 1.2).translate((-0.3, -0.6, -0.6))
    v, f = np.asarray(m.vertices), np.asarray(m.triangles)
    fit = Grid(100)
    c = fit.centers()
    inside = ((np.abs(c[:, 0]) < 0.3) & (np.abs(c[:, 1:]) < 0.6).all(axis=1)).reshape(fit.shape)
    slab = [Primitive.make(0, (0.1, 0.1), (0.3, 0.6, 0.6), np.eye(3), (0, 0, 0))]
    grown = [Primitive.make(0, (0.1, 0.1), (0.3 + 0.45 * fit.voxel, 0.6, 0.6), np.eye(3), (0, 0, 0))]
    assert voxel_iou(inside, grown, fit) >= voxel_iou(inside, slab, fit) > 0.99
    assert _check(v, f, slab)["iou"] > 0.985
    assert _check(v, f, grown)["iou"] < 0.94
