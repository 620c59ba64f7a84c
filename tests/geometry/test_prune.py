import numpy as np

from lightsq.geometry.grid import Grid
from lightsq.geometry.history import FillHistory
from lightsq.geometry.prune import (CONNECTOR, MAIN, OFFCUT, PruneConfig, classify, part_purity,
                                    prune_history)
from lightsq.primitives import Primitive
from lightsq.stages.prune import ResidualPrune

CFG = PruneConfig()
V = 0.02


def _history(rows, voxels=10):
    """rows: (primitive id, radius in voxels, [(updaters, voxels), ...]) per sphere."""
    group_row, group_voxels, member_group, member_id = [], [], [], []
    for k, (_, _, groups) in enumerate(rows):
        for members, n in groups:
            for m in members:
                member_group.append(len(group_row))
                member_id.append(m)
            group_row.append(k)
            group_voxels.append(n)
    return FillHistory(
        center=np.zeros((len(rows), 3)), radius=np.array([r[1] * V for r in rows]),
        component_voxels=np.full(len(rows), 100), primitive=np.array([r[0] for r in rows]),
        pruned=np.zeros(len(rows), bool), sphere_voxels=np.full(len(rows), voxels),
        group_row=np.array(group_row, int), group_voxels=np.array(group_voxels, int),
        member_group=np.array(member_group, int), member_id=np.array(member_id, int),
        reason=np.array([""] * len(rows)), unfilled=np.zeros((1, 1, 1), np.uint8))


def test_categories_from_the_update_history():
    is_main = {0, 1}.__contains__
    assert classify(0.8, [0], is_main, CFG) == MAIN
    assert classify(0.2, [0, 1], is_main, CFG) == CONNECTOR
    assert classify(0.2, [0], is_main, CFG) == OFFCUT
    # Updated only by non-main primitives: an offcut.
    assert classify(0.1, [5, 6], is_main, CFG) == OFFCUT


def test_hand_built_history_classifies_and_discards():
    # 0, 1: block/regrow mains. 2: an untouched region (main). 3: bridges 0 and 2 (both
    # main). 4: leftover of 0 alone. 5: a large offcut. 6: updated only by the offcut 5.
    rows = [(2, 3.0, []), (3, 2.0, [({0}, 4), ({2}, 4)]), (4, 2.0, [({0}, 8)]),
            (5, 4.0, [({1}, 9)]), (-1, 5.0, [({0}, 3)]), (6, 0.8, [({5}, 8)])]
    cats, kept = prune_history(_history(rows), {0, 1}, V, CFG)
    assert cats == {2: MAIN, 3: CONNECTOR, 4: OFFCUT, 5: OFFCUT, 6: OFFCUT}
    # Thresholds (voxels): main 1, connector 1.5, offcut 2.5.
    assert kept == {2, 3, 5}
    loose = PruneConfig(t_main=0, t_connector=0, t_offcut=0)
    assert prune_history(_history(rows), {0, 1}, V, loose)[1] == {2, 3, 4, 5, 6}
    strict = PruneConfig(t_main=5, t_connector=5, t_offcut=5)
    assert prune_history(_history(rows), {0, 1}, V, strict)[1] == set()


def test_a_discarded_primitive_counts_as_never_having_carved():
    # 2: an offcut of 0, discarded. 3: updated only by 2, so untouched as far as the kept
    # primitives go: a main, kept at 1.2 voxels (as an offcut it would go). 4: voxels
    # updated by 0 and then by 2 still count 0, so 4 bridges the mains 0 and 3.
    rows = [(2, 2.0, [({0}, 8)]), (3, 1.2, [({2}, 8)]), (4, 2.0, [({0, 2}, 6), ({3}, 2)])]
    cats, kept = prune_history(_history(rows), {0}, V, CFG)
    assert cats == {2: OFFCUT, 3: MAIN, 4: CONNECTOR}
    assert kept == {3, 4}
    # Had 2 been kept it would be 3's only updater, and 3 an offcut below 2.5 voxels.
    loose = PruneConfig(t_offcut=2.0)
    cats, kept = prune_history(_history(rows), {0}, V, loose)
    assert cats[3] == OFFCUT and 3 not in kept and 2 in kept


def test_a_discarded_main_does_not_make_later_candidates_connectors():
    rows = [(2, 0.5, [({0}, 1)]), (3, 2.0, [({0}, 5), ({2}, 5)])]
    cats, kept = prune_history(_history(rows), {0}, V, CFG)
    assert cats[2] == MAIN and 2 not in kept
    assert cats[3] == OFFCUT and 3 not in kept


def test_without_discarding_every_updater_counts():
    # The "w/o pruning" labels: 2 would be discarded, but it stays and updated 3.
    rows = [(2, 2.0, [({0}, 8)]), (3, 1.2, [({2}, 8)])]
    cats, _ = prune_history(_history(rows), {0}, V, CFG, forget_discarded=False)
    assert cats == {2: OFFCUT, 3: OFFCUT}


def test_thin_fill_primitives_straddling_two_parts_go():
    grid = Grid(round(2 / V))  # the history's radii are in units of V
    x = grid.centers()[:, 0].reshape(grid.shape)
    parts = np.where(x < 0, 0, 1).astype(np.int32)
    box = lambda k, t, a: Primitive.make(k, (0.2, 0.2), a, np.eye(3), t)
    prims = (box(0, (0.0, 0, 0), (0.2, 0.2, 0.03)),     # thin, across the cut
             box(1, (-0.5, 0, 0), (0.2, 0.2, 0.03)),    # thin, inside part 0
             box(2, (0.0, 0, 0), (0.2, 0.2, 0.2)))      # thick, across the cut
    assert part_purity(prims[0].params(), parts, grid) == 0.5
    assert part_purity(prims[1].params(), parts, grid) == 1.0
    history = _history([(0, 0.7, []), (1, 0.7, []), (2, 3.0, [])])
    loose = PruneConfig(t_main=0.5)
    kept = ResidualPrune(thresholds=loose, thin_radius=1.0)(prims, history, grid, parts)
    assert [p.translation[0] for p in kept["primitives"]] == [-0.5, 0.0]
    assert [p.id for p in kept["primitives"]] == [0, 1]
    off = ResidualPrune(thresholds=loose, thin_radius=0.0)(prims, history, grid, parts)
    assert len(off["primitives"]) == 3
