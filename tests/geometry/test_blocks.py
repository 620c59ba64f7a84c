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


def _l_shape(grid):
    """An L of two boxes: one merged part (label 0) whose pieces are the two boxes."""
    P = grid.centers().reshape(grid.shape + (3,))
    bar = np.max(np.abs(P - [0.0, -0.4, 0]) - [0.6, 0.15, 0.2], axis=-1)
    post = np.max(np.abs(P - [-0.45, 0.2, 0]) - [0.15, 0.45, 0.2], axis=-1)
    sdf = np.minimum(bar, post)
    pieces = np.full(grid.shape, -1, np.int32)
    pieces[post < 0] = 1
    pieces[bar < 0] = 0
    return np.where(sdf < 0, 0, -1).astype(np.int32), pieces, sdf


def test_a_merged_part_one_superquadric_cannot_follow_is_fitted_piece_by_piece():
    grid = Grid(48)
    merged, pieces, sdf = _l_shape(grid)
    cfg = Block().fit
    one, owners = block_fit(merged, sdf, grid, cfg, pieces=pieces, split_below=0.0)
    assert owners == [0]
    split, owners = block_fit(merged, sdf, grid, cfg, pieces=pieces, split_below=0.9)
    assert owners == [0, 0]  # both pieces' primitives belong to the merged part
    inside = merged.reshape(-1) == 0
    pts = grid.centers()

    def iou(found):
        cov = np.any([sq.inside(pts, *p) for p in found], axis=0)
        return np.count_nonzero(cov & inside) / np.count_nonzero(cov | inside)

    assert iou(split) > iou(one) + 0.1
    for p, label in zip(split, (0, 1)):  # one per piece, the larger (the bar) first
        cov = sq.inside(pts, *p)
        in_piece = np.count_nonzero(cov & (pieces.reshape(-1) == label))
        assert in_piece > 0.8 * np.count_nonzero(cov)


def test_a_merged_part_one_superquadric_stands_for_stays_whole():
    # A box cut in two by the split and merged back: one superquadric matches it well, so
    # the threshold leaves it whole.
    grid = Grid(48)
    P = grid.centers().reshape(grid.shape + (3,))
    sdf = np.max(np.abs(P) - [0.6, 0.3, 0.25], axis=-1)
    merged = np.where(sdf < 0, 0, -1).astype(np.int32)
    pieces = np.where(sdf < 0, (P[..., 0] > 0).astype(np.int32), -1)
    _, owners = block_fit(merged, sdf, grid, Block().fit, pieces=pieces, split_below=0.7)
    assert owners == [0]
