import numpy as np

from lightsq.geometry.prune import CONNECTOR, MAIN, OFFCUT, PruneConfig, classify, prune_history
from lightsq.stages.history import FillHistory

CFG = PruneConfig()
V = 0.02


def _history(rows):
    """rows: (primitive id, untouched share, radius in voxels, {carver: voxels})."""
    carver_row, carver_id, carver_voxels = [], [], []
    for k, (_, _, _, carvers) in enumerate(rows):
        for cid, n in carvers.items():
            carver_row.append(k)
            carver_id.append(cid)
            carver_voxels.append(n)
    return FillHistory(
        center=np.zeros((len(rows), 3)), radius=np.array([r[2] * V for r in rows]),
        component_voxels=np.full(len(rows), 100), primitive=np.array([r[0] for r in rows]),
        pruned=np.zeros(len(rows), bool), untouched=np.array([r[1] for r in rows]),
        carver_row=np.array(carver_row, int), carver_id=np.array(carver_id, int),
        carver_voxels=np.array(carver_voxels, int))


def test_categories_from_the_update_history():
    is_main = {0, 1}.__contains__
    assert classify(0.8, [0], is_main, CFG) == MAIN
    assert classify(0.2, [0, 1], is_main, CFG) == CONNECTOR
    assert classify(0.2, [0], is_main, CFG) == OFFCUT
    # Updated only by non-main primitives: an offcut.
    assert classify(0.1, [5, 6], is_main, CFG) == OFFCUT


def test_hand_built_history_classifies_and_discards():
    # 0, 1: block/regrow mains. 2: an untouched region (main). 3: bridges 0 and 2 (both
    # main). 4: leftover of 0 alone. 5: a large offcut. 6: updated only by the offcut 4.
    rows = [(2, 0.9, 3.0, {}), (3, 0.3, 2.0, {0: 10, 2: 8}), (4, 0.2, 2.0, {0: 30}),
            (5, 0.1, 4.0, {1: 40}), (-1, 0.0, 5.0, {0: 3}), (6, 0.2, 0.8, {4: 12})]
    cats, kept = prune_history(_history(rows), {0, 1}, V, CFG)
    assert cats == {2: MAIN, 3: CONNECTOR, 4: OFFCUT, 5: OFFCUT, 6: OFFCUT}
    # Thresholds (voxels): main 1, connector 1.5, offcut 2.5.
    assert kept == {2, 3, 5}
    loose = PruneConfig(t_main=0, t_connector=0, t_offcut=0)
    assert prune_history(_history(rows), {0, 1}, V, loose)[1] == {2, 3, 4, 5, 6}
    strict = PruneConfig(t_main=5, t_connector=5, t_offcut=5)
    assert prune_history(_history(rows), {0, 1}, V, strict)[1] == set()


def test_a_discarded_main_does_not_make_later_candidates_connectors():
    rows = [(2, 0.9, 0.5, {}), (3, 0.2, 2.0, {0: 5, 2: 5})]
    cats, kept = prune_history(_history(rows), {0}, V, CFG)
    assert cats[2] == MAIN and 2 not in kept
    assert cats[3] == OFFCUT and 3 not in kept
