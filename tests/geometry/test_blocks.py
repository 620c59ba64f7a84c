"""Block starts and block fits (§3.3.2 step 1)."""

import numpy as np
import pytest

from lightsq import shapes
from lightsq.geometry import superquadric as sq
from lightsq.geometry.blocks import block_fit, regrow
from lightsq.geometry.carve import carve_into
from lightsq.geometry.fit import Field, FitConfig, SQState, fit_superquadric, moment_init
from lightsq.geometry.grid import Grid
from lightsq.stages.blocks import Block


@pytest.mark.parametrize("turn", [0.0, 0.3, 0.785])
def test_a_square_plate_starts_with_axes_along_its_edges(turn):
    # The in-plane moments of a square tie, so eigh's axes are arbitrary in that plane,
    # and a box fitted from a turned start settles as a diamond.
    g = Grid(48)
    R = sq.rotation_from_increment(np.eye(3), np.array([0.0, 0.0, turn]))
    pts = g.centers()
    inside = sq.inside(pts, np.array([0.1, 0.1]), np.array([0.5, 0.5, 0.15]), R, np.zeros(3))
    init = moment_init(pts[inside], np.zeros(3), 0.15, g.voxel, reach=np.inf, settle_ties=True)
    normal = int(np.argmin(np.exp(init.log_a)))
    assert abs(init.R[:, normal] @ [0, 0, 1]) > 0.99
    for k in {0, 1, 2} - {normal}:
        assert np.abs(R[:2, :2].T @ init.R[:2, k]).max() > np.cos(np.radians(3))  # along an edge


def test_distinct_moments_keep_their_principal_axes():
    g = Grid(48)
    R = sq.rotation_from_increment(np.eye(3), np.array([0.0, 0.0, 0.4]))
    pts = g.centers()
    inside = sq.inside(pts, np.array([1.0, 1.0]), np.array([0.7, 0.35, 0.2]), R, np.zeros(3))
    plain = moment_init(pts[inside], np.zeros(3), 0.2, g.voxel, reach=np.inf)
    settled = moment_init(pts[inside], np.zeros(3), 0.2, g.voxel, reach=np.inf, settle_ties=True)
    np.testing.assert_array_equal(plain.R, settled.R)
    assert abs(settled.R[:, int(np.argmax(settled.log_a))] @ R[:, 0]) > 0.999


def _box_and_ring(grid):
    """Part 0: a box. Part 1: a thin ring, which no single superquadric stands for."""
    P = grid.centers().reshape(grid.shape + (3,))
    box = np.max(np.abs(P - [-0.5, 0, 0]) - [0.25, 0.2, 0.2], axis=-1)
    radial = np.linalg.norm(P[..., :2] - [0.47, 0], axis=-1)
    ring = np.maximum(np.abs(radial - 0.42) - 0.05, np.abs(P[..., 2]) - 0.05)
    labels = np.full(grid.shape, -1, np.int32)
    labels[box < 0] = 0
    labels[ring < 0] = 1
    return labels, np.minimum(box, ring)


def test_a_part_one_superquadric_cannot_stand_for_gets_no_block():
    grid = Grid(64)
    labels, sdf = _box_and_ring(grid)
    cfg = Block().fit
    found, owners = block_fit(labels, sdf, grid, cfg, min_part_iou=0.25)
    assert owners == [0]
    cov = sq.inside(grid.centers(), *found[0])
    box = labels.reshape(-1) == 0
    assert np.count_nonzero(cov & box) / np.count_nonzero(cov | box) > 0.8
    assert block_fit(labels, sdf, grid, cfg)[1] == [0, 1]  # without the bound, a sliver


def test_regrow_refits_each_block_against_all_the_others_carved():
    # Eq. (7) written out: primitive i is refitted against the SDF carved by every other
    # one in its current state. The regrow keeps that target by re-carving only the boxes
    # of the two primitives that change between steps; the results must be the same.
    grid = Grid(24)
    parts = shapes.table()
    sdf = shapes.union_sdf(grid.centers(), parts)[0].reshape(grid.shape).astype(np.float32)
    block = [(s, 0.8 * a, R, t) for s, a, R, t in parts]  # shrunk: each refit moves
    cfg = FitConfig(n_iter=4)
    current = list(block)
    for i in range(len(current)):
        target = sdf.copy()
        for j, params in enumerate(current):
            if j != i:
                carve_into(target, grid, params)
        s, a, R, t = current[i]
        state = fit_superquadric(Field(target, grid), SQState(np.array(s), np.log(a),
                                                              np.array(R), np.array(t)), cfg)
        current[i] = state.params()  # min_voxels=0 below: every refit is kept
    params, moved, _, _ = regrow(block, sdf, grid, cfg, min_voxels=0)
    assert all(moved)
    for got, want in zip(params, current):
        assert all(np.array_equal(np.asarray(x), np.asarray(y)) for x, y in zip(got, want))
