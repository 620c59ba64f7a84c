"""The primitive budget: at most K primitives, IoU never lower for a larger K, merges."""

import numpy as np
import pytest

from lightsq import shapes
from lightsq.geometry import budget
from lightsq.geometry.budget import BudgetConfig, reduce_to_budget
from lightsq.geometry.fit import FitConfig
from lightsq.geometry.grid import Grid
from lightsq.metrics.volume import voxel_iou
from lightsq.primitives import Primitive
from lightsq.stages.budget import GreedyBudget

# Its tests share module-scoped runs: one worker takes them all (pytest-xdist).
pytestmark = pytest.mark.xdist_group("budget")

GRID = Grid(32)
FIT = FitConfig(n_iter=6)  # short merge fits keep the test fast


def _sdf(parts):
    return shapes.union_sdf(GRID.centers(), parts)[0].reshape(GRID.shape).astype(np.float32)


def _iou(sdf, params):
    return voxel_iou(sdf < 0, [Primitive.make(i, *p) for i, p in enumerate(params)], GRID)


@pytest.fixture(scope="module")
def table_pieces():
    """The table's parts with its top cut in two halves along x: six primitives."""
    parts = shapes.table()
    top = parts[0]
    halves = [shapes.part(top[0], [0.4, 0.5, 0.08], [sx * 0.4, 0, 0]) for sx in (-1, 1)]
    return _sdf(parts), halves + parts[1:]


@pytest.fixture(scope="module")
def reduced(table_pieces):
    sdf, pieces = table_pieces
    return {k: reduce_to_budget(pieces, sdf, GRID, BudgetConfig(k, FIT)) for k in (1, 2, 3, 5)}


def test_at_most_k_primitives_and_iou_never_lower_for_a_larger_budget(table_pieces, reduced):
    sdf, pieces = table_pieces
    ious = []
    for k, kept in reduced.items():
        assert 1 <= len(kept) <= k
        ious.append(_iou(sdf, [p for p, _ in kept]))
    assert ious == sorted(ious)
    # Each input stands for one output at most (dropped ones for none).
    for kept in reduced.values():
        used = [s for _, src in kept for s in src]
        assert len(used) == len(set(used)) and set(used) <= set(range(len(pieces)))


def test_the_two_halves_of_the_top_merge_before_a_leg_is_lost(table_pieces, reduced):
    sdf, pieces = table_pieces
    kept = reduced[5]
    assert (0, 1) in [src for _, src in kept]  # the halves, refitted as one
    # The refitted top covers at least what the two halves did (their cut corners too).
    assert _iou(sdf, [p for p, _ in kept]) >= _iou(sdf, pieces)


def test_deterministic(table_pieces, reduced):
    sdf, pieces = table_pieces
    again = reduce_to_budget(pieces, sdf, GRID, BudgetConfig(3, FIT))
    assert [src for _, src in again] == [src for _, src in reduced[3]]
    for (a, _), (b, _) in zip(again, reduced[3]):
        assert all(np.array_equal(x, y) for x, y in zip(a, b))


def test_a_primitive_mostly_outside_is_dropped_even_within_budget(table_pieces):
    sdf, pieces = table_pieces
    stray = shapes.part([1, 1], [0.2, 0.2, 0.2], [0, 0, 0.7])  # floats above the table
    kept = reduce_to_budget(pieces + [stray], sdf, GRID, BudgetConfig(10, FIT))
    used = {s for _, src in kept for s in src}
    assert len(pieces) not in used and used == set(range(len(pieces)))


def test_stage_passes_through_without_a_budget_and_renumbers_with_one(table_pieces):
    sdf, pieces = table_pieces
    prims = tuple(Primitive.make(i, *p, stage="block") for i, p in enumerate(pieces))
    assert GreedyBudget()(prims, sdf, GRID)["primitives"] == prims
    out = GreedyBudget(max_primitives=2, fit=FitConfig(n_iter=4))(prims, sdf, GRID)["primitives"]
    assert [p.id for p in out] == list(range(len(out))) and len(out) <= 2
    assert {p.stage for p in out} == {"block"}


def test_what_the_budget_keeps_is_then_refined_together():
    # An L of two boxes, abstracted by the two shrunk (the gap they leave is missed) and a
    # small third one inside the first: the budget of two drops the third, then the two
    # kept are refined together and grow into what they missed.
    legs = [shapes.part([0.2, 0.2], [0.5, 0.2, 0.2], [-0.2, 0.0, 0.0]),
            shapes.part([0.2, 0.2], [0.2, 0.5, 0.2], [0.5, 0.3, 0.0])]
    sdf = _sdf(legs)
    shrunk = [(s, 0.8 * a, R, t) for s, a, R, t in legs]
    stray = shapes.part([1.0, 1.0], [0.1, 0.1, 0.1], [-0.2, 0.0, 0.0])
    prims = tuple(Primitive.make(i, *p, stage="fill") for i, p in enumerate(shrunk + [stray]))
    plain = GreedyBudget(max_primitives=2, fit=FIT, refine_iterations=0)(prims, sdf, GRID)["primitives"]
    joint = GreedyBudget(max_primitives=2, fit=FIT)(prims, sdf, GRID)["primitives"]
    assert len(joint) == len(plain) == 2
    assert voxel_iou(sdf < 0, joint, GRID) > voxel_iou(sdf < 0, plain, GRID) + 0.05


def test_the_stage_refines_with_its_own_steps_weight_and_final_truncation(table_pieces,
                                                                         monkeypatch):
    seen = []
    monkeypatch.setattr("lightsq.stages.budget.refine_kept",
                        lambda kept, sdf, grid, cfg: seen.append(cfg))
    sdf, pieces = table_pieces
    prims = tuple(Primitive.make(i, *p) for i, p in enumerate(pieces))
    GreedyBudget(max_primitives=2, fit=FIT, refine_iterations=5, overlap_weight=2.5,
                 refine_tau_end=0.25)(prims, sdf, GRID)
    assert [(c.iterations, c.overlap_weight, c.tau_end) for c in seen] == [(5, 2.5, 0.25)]


def test_an_iou_allowance_compacts_without_a_count_and_stays_within_it(table_pieces):
    sdf, pieces = table_pieces
    start = _iou(sdf, pieces)
    kept = reduce_to_budget(pieces, sdf, GRID, BudgetConfig(None, FIT, max_iou_loss=0.05))
    assert len(kept) < len(pieces) - 1
    assert _iou(sdf, [p for p, _ in kept]) >= start - 0.05 - 1e-9
    # No allowance: only the steps that raise the IoU, here the top's halves as one.
    none = reduce_to_budget(pieces, sdf, GRID, BudgetConfig(None, FIT, max_iou_loss=0.0))
    assert [src for _, src in none] == [(0, 1), (2,), (3,), (4,), (5,)]
    assert _iou(sdf, [p for p, _ in none]) >= start


def test_merges_only_keep_every_input_and_drops_only_merge_none(table_pieces):
    sdf, pieces = table_pieces
    merged = reduce_to_budget(pieces, sdf, GRID, BudgetConfig(None, FIT, max_iou_loss=0.05,
                                                               drop=False))
    assert sorted(s for _, src in merged for s in src) == list(range(len(pieces)))
    assert len(merged) < len(pieces)
    # A leg costs 0.053 of IoU to drop: one goes.
    dropped = reduce_to_budget(pieces, sdf, GRID, BudgetConfig(None, FIT, max_iou_loss=0.06,
                                                                merge=False))
    assert all(len(src) == 1 for _, src in dropped) and len(dropped) == len(pieces) - 1


def _box(lo, shape):
    box = budget._Box.__new__(budget._Box)
    box.lo, box.mask, box.grown = np.array(lo), np.ones(shape, bool), None
    box.volume = int(box.mask.sum())
    box.hi = box.lo + np.array(shape)
    return box


def test_the_overlap_price_charges_what_a_step_adds_to_the_overlap():
    # A 10^3 interior covered by two halves; replacing the left one by a box that also
    # reaches 2 voxel layers into the right one changes no IoU and adds 200 voxels of
    # overlap.
    interior = np.ones((10, 10, 10), bool)
    left, right = _box((0, 0, 0), (5, 10, 10)), _box((5, 0, 0), (5, 10, 10))
    wider = _box((0, 0, 0), (7, 10, 10))
    for price in (0.0, 3.0):
        cov = budget._Coverage(interior, {0: left, 1: right}, overlap_cost=price)
        delta = cov.replace_delta((left,), (wider,))
        assert delta == (0, 0, 200)
        assert cov.cost(delta) == pytest.approx(price * 200 / 1000)
        # Dropping the right half loses the 500 voxels only it covers, and no overlap.
        assert cov.cost(cov.drop_delta(right)) == pytest.approx(0.5)
