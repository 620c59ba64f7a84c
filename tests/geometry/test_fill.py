import numpy as np
import pytest

from lightsq.geometry import superquadric as sq
from lightsq.geometry.carve import carve_into
from lightsq.geometry.fill import FillConfig, UpdateLog, carving_fill
from lightsq.geometry.grid import Grid


def _field(grid, prims):
    pts = grid.centers()
    return np.min([sq.radial_sdf(pts, *p) for p in prims], axis=0).reshape(grid.shape)


def test_single_superquadric_is_recovered():
    grid = Grid(48)
    R = sq.rotation_from_increment(np.eye(3), np.array([0.0, 0.0, 0.5]))
    truth = (np.array([0.5, 0.8]), np.array([0.55, 0.35, 0.25]), R, np.array([0.05, -0.1, 0.0]))
    res = carving_fill(_field(grid, [truth]), grid, FillConfig())
    eps, a, Rf, t = res.primitives[0]
    V = grid.voxel
    assert np.linalg.norm(t - truth[3]) < V
    # Axes match up to order/sign: compare the sorted scales and the longest axis direction.
    assert np.allclose(np.sort(a), np.sort(truth[1]), atol=1.5 * V)
    long_axis = Rf[:, np.argmax(a)]
    assert abs(long_axis @ R[:, 0]) > 0.97
    assert sum(sq.volume(p[0], p[1]) for p in res.primitives[1:]) < 0.05 * sq.volume(*truth[:2])


def test_two_disjoint_superquadrics_give_two_primitives():
    grid = Grid(40)
    a = (np.array([1.0, 1.0]), np.full(3, 0.3), np.eye(3), np.array([-0.5, 0, 0]))
    b = (np.array([0.3, 0.3]), np.array([0.25, 0.3, 0.2]), np.eye(3), np.array([0.5, 0.1, 0]))
    res = carving_fill(_field(grid, [a, b]), grid, FillConfig())
    assert len(res.primitives) == 2
    centres = sorted(p[3][0] for p in res.primitives)
    assert centres == pytest.approx([-0.5, 0.5], abs=grid.voxel)


def test_carving_keeps_overlap_low_and_records_history():
    grid = Grid(40)
    parts = [(np.array([1.0, 1.0]), np.full(3, 0.35), np.eye(3), np.array([-0.3, 0, 0])),
             (np.array([1.0, 1.0]), np.full(3, 0.35), np.eye(3), np.array([0.3, 0, 0]))]
    sdf = _field(grid, parts)
    res = carving_fill(sdf, grid, FillConfig())
    pts = grid.centers()
    counts = np.sum([sq.inside(pts, *p) for p in res.primitives], axis=0)
    assert counts.sum() / np.count_nonzero(counts) < 1.03
    interior = sdf.ravel() < 0
    assert np.count_nonzero((counts > 0) & interior) / np.count_nonzero(interior) > 0.85
    # The history: first attempt untouched, every accepted primitive owns voxels.
    assert res.attempts[0].sphere_untouched == 1.0
    owned = set(np.unique(res.owner[res.owner >= 0]).tolist())
    assert owned == set(range(len(res.primitives)))
    assert np.array_equal(sdf, _field(grid, parts))  # the input is not modified


def test_update_log_keeps_every_updater_of_a_voxel():
    # A slab, carved by a box over its left half (0) and then a box over its middle (1):
    # voxels near the middle were updated by both, the owner array keeps only 1.
    grid = Grid(32)
    slab = (np.array([0.1, 0.1]), np.array([0.8, 0.4, 0.4]), np.eye(3), np.zeros(3))
    sdf = _field(grid, [slab]).astype(np.float32)
    prior = np.full(grid.shape, -1, np.int32)
    prior[:2] = 7  # an earlier stage's carver, handed over as the owner array
    owner, log = prior.copy(), UpdateLog(prior.copy())
    boxes = [(np.array([0.1, 0.1]), np.array([0.3, 0.35, 0.35]), np.eye(3), np.array([-0.45, 0, 0])),
             (np.array([0.1, 0.1]), np.array([0.2, 0.35, 0.35]), np.eye(3), np.array([-0.05, 0, 0]))]
    for index, params in enumerate(boxes):
        carve_into(sdf, grid, params, owner, index)
        log.add(owner, grid, params, index)
    voxels, groups = log.sphere(grid, np.array([-0.2, 0.0, 0.0]), 0.12)
    by = dict(groups)
    assert frozenset({0, 1}) in by  # the last carver alone would lose 0 here
    assert set().union(*by) == {0, 1}
    assert sum(by.values()) <= voxels
    # Far from both boxes, near the earlier stage's voxels: only its carver, or nobody.
    voxels, groups = log.sphere(grid, grid.point_of(np.array([1, 16, 16])), 0.05)
    assert voxels > 0 and {m for g, _ in groups for m in g} == {7}
    voxels, groups = log.sphere(grid, np.array([0.6, 0.0, 0.0]), 0.1)
    assert voxels > 0 and groups == ()


def test_max_failures_stops_after_that_many_rejected_fits_in_a_row():
    grid = Grid(32)
    balls = [(np.array([1.0, 1.0]), np.full(3, 0.18), np.eye(3), np.array([x, y, 0.0]))
             for x in (-0.5, 0.5) for y in (-0.5, 0.5)]
    sdf = _field(grid, balls)
    never = dict(min_new_voxels=10**6)  # no fit covers that much: every one is rejected
    free = carving_fill(sdf, grid, FillConfig(**never))
    capped = carving_fill(sdf, grid, FillConfig(max_failures=2, **never))
    assert len(free.attempts) >= 4 and not any(a.accepted for a in free.attempts)
    assert len(capped.attempts) == 2
    # Accepted fits reset the count: with normal settings the cap changes nothing here.
    assert len(carving_fill(sdf, grid, FillConfig(max_failures=1)).primitives) == 4
