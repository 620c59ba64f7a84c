"""Joint refinement: a gap between two boxes closes, an overlap parts."""

from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf

from lightsq.geometry.fit import SQState
from lightsq.geometry.grid import Grid
from lightsq.geometry.joint import JointConfig, refine_joint
from lightsq.geometry import occupancy
from lightsq.stages.refine import JointRefine
from lightsq import shapes

GRID = Grid(40)
BOXES = [shapes.part((0.2, 0.2), (0.3, 0.3, 0.3), (-0.3, 0.0, 0.0)),
         shapes.part((0.2, 0.2), (0.3, 0.3, 0.3), (0.3, 0.0, 0.0))]


def _pipeline_default() -> JointConfig:
    """The refinement as the pipeline runs it (conf/stage/refine_joint/lm.yaml)."""
    conf = OmegaConf.load(Path(__file__).parents[2] / "conf/stage/refine_joint/lm.yaml")
    return JointRefine(**{k: v for k, v in conf.items() if k != "_target_"}).config()


#: The paper-scale truncation (10 steps, lambda 10, tau 2 -> 1 voxels) and the pipeline's.
SETTINGS = pytest.mark.parametrize("cfg", [JointConfig(iterations=10, overlap_weight=10.0),
                                           _pipeline_default()], ids=["tau1", "default"])


def _target():
    sdf, _ = shapes.union_sdf(GRID.centers(), BOXES)
    return sdf.reshape(GRID.shape)


def _state(scale, tx):
    return SQState(np.array([0.2, 0.2]), np.log(np.asarray(scale, float)), np.eye(3),
                   np.array([tx, 0.0, 0.0]))


def _measures(states, sdf):
    params = [(s.eps, np.exp(s.log_a), s.R, s.t) for s in states]
    union = occupancy.union_inside(params, GRID)
    counts = sum(occupancy.union_inside([p], GRID).astype(int) for p in params)
    inside = sdf < 0
    iou = np.count_nonzero(union & inside) / np.count_nonzero(union | inside)
    return iou, counts[union].sum() / union.sum()


@SETTINGS
def test_a_gap_between_two_boxes_closes(cfg):
    sdf = _target()
    # Both shrunk along x away from the shared face: a 4-voxel gap between them.
    start = [_state((0.22, 0.3, 0.3), -0.38), _state((0.22, 0.3, 0.3), 0.38)]
    iou0, _ = _measures(start, sdf)
    out = refine_joint(start, sdf, GRID, cfg)
    iou1, overlap = _measures(out, sdf)
    assert iou0 < 0.8 and iou1 > 0.95 and overlap < 1.03
    assert out[0].t[0] < 0 < out[1].t[0]


@SETTINGS
def test_two_overlapping_boxes_part(cfg):
    sdf = _target()
    # Both grown along x into each other: 3 voxels of overlap.
    start = [_state((0.38, 0.3, 0.3), -0.22), _state((0.38, 0.3, 0.3), 0.22)]
    _, overlap0 = _measures(start, sdf)
    out = refine_joint(start, sdf, GRID, cfg)
    iou1, overlap1 = _measures(out, sdf)
    assert overlap0 > 1.1 and overlap1 < 1.03 and iou1 > 0.95


@pytest.mark.parametrize("lam", [2.5, 10.0])
def test_an_overlap_offset_leaves_less_overlap(lam):
    # A ball of radius 0.6 split between two overlapping ellipsoids: no two superquadrics
    # make a ball, so the matching keeps them overlapping, shallowly, where the plain
    # quadratic penalty fades out.
    sdf = (np.linalg.norm(GRID.centers(), axis=1) - 0.6).reshape(GRID.shape)
    start = [SQState(np.ones(2), np.log([0.35, 0.6, 0.6]), np.eye(3), np.array([tx, 0.0, 0.0]))
             for tx in (-0.28, 0.28)]
    runs = [refine_joint(start, sdf, GRID, JointConfig(iterations=24, overlap_weight=lam,
                                                       overlap_offset=offset))
            for offset in (0.0, 0.5)]
    (iou0, overlap0), (iou1, overlap1) = (_measures(out, sdf) for out in runs)
    assert overlap1 - 1.0 < 0.8 * (overlap0 - 1.0)
    assert iou1 > iou0 - 0.02


def test_no_iterations_or_no_primitives_pass_through():
    sdf = _target()
    start = [_state((0.3, 0.3, 0.3), -0.3)]
    same = refine_joint(start, sdf, GRID, JointConfig(iterations=0))
    np.testing.assert_array_equal(same[0].t, start[0].t)
    assert refine_joint([], sdf, GRID, JointConfig()) == []


def test_the_two_nearest_distances_skip_no_primitive_that_matters():
    # Bounds skip most (point, primitive) pairs; the two smallest distances and their
    # owners must be those of evaluating every primitive whose box holds the point.
    from scipy.spatial.transform import Rotation

    from lightsq.geometry import superquadric as sq
    from lightsq.geometry.joint import _Union, _Voxels

    rng = np.random.default_rng(3)
    # exponents past 2 too: the bounds do not hold there, and those are never skipped
    states = [SQState(rng.uniform(0.1, 2.6, 2), np.log(rng.uniform(0.05, 0.4, 3)),
                      Rotation.random(random_state=int(s)).as_matrix(), rng.uniform(-0.5, 0.5, 3))
              for s in rng.integers(0, 10**6, 12)]
    union = _Union(states, pad=0.3)
    # a scattered third of a 40^3 grid's voxels, looked up through the voxel map
    grid = Grid(40)
    idx = np.argwhere(rng.random(grid.shape) < 0.3)
    voxels = _Voxels(idx, grid)
    points = voxels.points
    d1, a1, d2, a2 = union.nearest(voxels)
    full = np.full((len(points), len(states)), np.inf)
    for k, s in enumerate(states):
        held = np.all((points >= union.lo[k]) & (points <= union.hi[k]), axis=1)
        full[held, k] = sq.radial_sdf(points[held], *s.params())
    order = np.argsort(full, axis=1, kind="stable")
    rows = np.arange(len(points))
    np.testing.assert_allclose(d1, full[rows, order[:, 0]], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(d2, full[rows, order[:, 1]], rtol=1e-9, atol=1e-12)
    found = np.isfinite(d2)
    assert found.sum() > 1000                      # the boxes overlap: the test has teeth
    np.testing.assert_array_equal(a1[np.isfinite(d1)], order[np.isfinite(d1), 0])
    np.testing.assert_array_equal(a2[found], order[found, 1])


def _ten_random_primitives(seed):
    """Ten superquadrics of random shape, size, rotation and centre, overlapping on GRID."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(seed)
    return [SQState(rng.uniform(0.2, 1.8, 2), np.log(rng.uniform(0.1, 0.4, 3)),
                    Rotation.random(random_state=int(s)).as_matrix(), rng.uniform(-0.4, 0.4, 3))
            for s in rng.integers(0, 10**6, 10)]


def test_the_two_nearest_distances_are_exact_below_the_cutoff():
    from lightsq.geometry.joint import _Union, _Voxels

    states = _ten_random_primitives(4)
    voxels = _Voxels(np.argwhere(np.ones(GRID.shape, bool)), GRID)
    union = _Union(states, pad=0.2)
    exact = union.nearest(voxels)
    for cutoff in (0.0, 0.05):
        d1, a1, d2, a2 = union.nearest(voxels, cutoff)
        for got, owner, want, want_owner in ((d1, a1, exact[0], exact[1]), (d2, a2, exact[2], exact[3])):
            below = want < cutoff
            assert below.sum() > 500 and (~below).sum() > 500
            np.testing.assert_array_equal(got[below], want[below])
            np.testing.assert_array_equal(owner[below], want_owner[below])
            assert np.all(got[~below] >= cutoff)


def _long_box_and_a_small_start():
    """A long box's SDF and a small primitive far from filling it, off centre."""
    box = shapes.part((0.2, 0.2), (0.6, 0.3, 0.3), (0.0, 0.0, 0.0))
    sdf = shapes.union_sdf(GRID.centers(), [box])[0].reshape(GRID.shape)
    return sdf, _state((0.15, 0.15, 0.15), 0.3)


def test_each_primitive_moves_at_most_max_move_from_its_start():
    # Beyond the band nothing would stop a primitive growing, so each stays near its start.
    sdf, start = _long_box_and_a_small_start()
    free = refine_joint([start], sdf, GRID, JointConfig(iterations=10, max_move=20.0))[0]
    assert np.exp(free.log_a).max() > 0.15 + 2.5 * GRID.voxel   # it wants to grow further
    out = refine_joint([start], sdf, GRID, JointConfig(iterations=10, max_move=1.0))[0]
    grown = np.exp(out.log_a) - np.exp(start.log_a)
    assert grown.max() > 0.5 * GRID.voxel and grown.max() <= GRID.voxel * (1 + 1e-9)
    assert np.abs(out.t - start.t).max() <= GRID.voxel * (1 + 1e-9)


def test_structural_primitives_move_at_most_structural_max_move():
    sdf, start = _long_box_and_a_small_start()
    parts = np.where(sdf < 0, 0, -1)
    fixed = refine_joint([start], sdf, GRID, JointConfig(iterations=10), parts, [True])[0]
    np.testing.assert_array_equal(fixed.log_a, start.log_a)
    np.testing.assert_array_equal(fixed.t, start.t)
    cfg = JointConfig(iterations=10, max_move=20.0, structural_max_move=1.0)
    out = refine_joint([start], sdf, GRID, cfg, parts, [True])[0]
    grown = np.exp(out.log_a) - np.exp(start.log_a)
    assert grown.max() > 0.5 * GRID.voxel and grown.max() <= GRID.voxel * (1 + 1e-9)
    # a primitive that is not structural takes the larger bound
    free = refine_joint([start], sdf, GRID, cfg, parts, [False])[0]
    assert np.exp(free.log_a).max() > 0.15 + 2.5 * GRID.voxel


def test_distances_of_a_larger_truncation_serve_a_smaller_one():
    # The refinement reuses an accepted trial's distances, taken at the previous (larger)
    # truncation with its larger pad, as the next iteration's: below the smaller
    # truncation they must be those a fresh query gives.
    from lightsq.geometry.joint import _Union, _Voxels

    states = _ten_random_primitives(5)
    voxels = _Voxels(np.argwhere(np.ones(GRID.shape, bool)), GRID)
    V, band = GRID.voxel, 2.0
    big, small = 2.0 * V, 1.2 * V
    reused = _Union(states, band * big + V).nearest(voxels, big)
    fresh = _Union(states, band * small + V).nearest(voxels, small)
    for got, owner, want, want_owner in ((reused[0], reused[1], fresh[0], fresh[1]),
                                         (reused[2], reused[3], fresh[2], fresh[3])):
        below = want < small
        assert below.sum() > 500 and (got >= small).sum() > 500
        np.testing.assert_array_equal(got[below], want[below])
        np.testing.assert_array_equal(owner[below], want_owner[below])
        assert np.all(want[got >= small] >= small)


def test_trespass_is_a_primitive_covering_what_is_foreign_to_it():
    from lightsq.geometry.joint import _Foreign

    rng = np.random.default_rng(6)
    n, m = 5000, 6
    label = rng.integers(-1, 3, n)                    # -1: in no part
    start = rng.integers(-1, m, n)                    # who covered each voxel at the start
    home = np.array([0, 1, -1, 2, 0, -1])             # -1: not structural
    rule = _Foreign(label, start, home)
    d1, a1 = rng.normal(size=n), rng.integers(-1, m, n)
    want = np.zeros(n, bool)
    for k in range(m):
        mine = rule.of(k)
        if mine is not None:
            want |= (a1 == k) & (d1 < 0) & mine
    got = rule.trespass(d1, a1)
    assert want.sum() > 100
    np.testing.assert_array_equal(got, want)
