"""Structure scores: each primitive's share of volume in one known part."""

import numpy as np

from lightsq import shapes
from lightsq.geometry.grid import Grid
from lightsq.metrics.structure import structure_scores
from lightsq.primitives import Frame, Primitive

FRAME = Frame(center=(0.0, 0.0, 0.3), scale=0.8)  # the snowman, z in [-0.95, 1.15], in the grid
GRID = Grid(64)


def _normalized(params):
    s, a, R, t = params
    return Primitive.make(0, s, np.asarray(a) / FRAME.scale, R,
                          (np.asarray(t) - FRAME.center) / FRAME.scale)


def test_a_primitive_that_is_a_known_part_is_all_that_part_where_parts_overlap():
    # The snowman's head pokes 0.07 into its hat box: the overlap is both parts', so the
    # hat box itself is all hat, as the head is all head.
    parts = shapes.snowman()
    head, hat = parts[2], parts[3]
    scores = structure_scores([_normalized(head), _normalized(hat)], parts, FRAME, GRID)
    assert scores["purity"] == [1.0, 1.0] and scores["part_of"] == [2, 3]


def test_a_primitive_across_two_parts_is_impure():
    parts = shapes.snowman()
    # a box from the middle sphere's centre to the head's: half in each
    across = shapes.part([0.2, 0.2], [0.15, 0.15, 0.25], [0, 0, 0.53])
    scores = structure_scores([_normalized(across)], parts, FRAME, GRID)
    assert 0.4 < scores["purity"][0] < 0.9 and scores["part_of"] == [-1]
    assert scores["pure_share"] == 0.0 and scores["parts_covered"] == 0.0
