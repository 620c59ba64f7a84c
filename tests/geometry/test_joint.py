"""Joint refinement: a gap between two boxes closes, an overlap parts."""

import numpy as np

from lightsq.geometry.fit import SQState
from lightsq.geometry.grid import Grid
from lightsq.geometry.joint import JointConfig, refine_joint
from lightsq.geometry import occupancy
from lightsq import shapes

GRID = Grid(40)
BOXES = [shapes.part((0.2, 0.2), (0.3, 0.3, 0.3), (-0.3, 0.0, 0.0)),
         shapes.part((0.2, 0.2), (0.3, 0.3, 0.3), (0.3, 0.0, 0.0))]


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


def test_a_gap_between_two_boxes_closes():
    sdf = _target()
    # Both shrunk along x away from the shared face: a 4-voxel gap between them.
    start = [_state((0.22, 0.3, 0.3), -0.38), _state((0.22, 0.3, 0.3), 0.38)]
    iou0, _ = _measures(start, sdf)
    out = refine_joint(start, sdf, GRID, JointConfig(iterations=10))
    iou1, overlap = _measures(out, sdf)
    assert iou0 < 0.8 and iou1 > 0.95 and overlap < 1.03
    assert out[0].t[0] < 0 < out[1].t[0]


def test_two_overlapping_boxes_part():
    sdf = _target()
    # Both grown along x into each other: 3 voxels of overlap.
    start = [_state((0.38, 0.3, 0.3), -0.22), _state((0.38, 0.3, 0.3), 0.22)]
    _, overlap0 = _measures(start, sdf)
    out = refine_joint(start, sdf, GRID, JointConfig(iterations=10, overlap_weight=10.0))
    iou1, overlap1 = _measures(out, sdf)
    assert overlap0 > 1.1 and overlap1 < 1.03 and iou1 > 0.95


def test_no_iterations_or_no_primitives_pass_through():
    sdf = _target()
    start = [_state((0.3, 0.3, 0.3), -0.3)]
    same = refine_joint(start, sdf, GRID, JointConfig(iterations=0))
    np.testing.assert_array_equal(same[0].t, start[0].t)
    assert refine_joint([], sdf, GRID, JointConfig()) == []
