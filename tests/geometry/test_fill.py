import numpy as np
import pytest

from lightsq import shapes
from lightsq.geometry import fill
from lightsq.geometry import superquadric as sq
from lightsq.geometry.carve import carve_box, carve_into
from lightsq.geometry.fill import FillConfig, UpdateLog, carving_fill
from lightsq.geometry.grid import Grid
from lightsq.geometry.prune import PruneConfig, prune_history, sphere_updates
from lightsq.geometry.history import FillHistory
from lightsq.geometry.labelkernels import interior_components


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
    first = res.attempts[0]
    assert sphere_updates(first.sphere_groups, first.sphere_voxels)[0] == 1.0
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
    prior[:12] = 7  # an earlier stage's carver, handed over as the owner array
    owner, log = prior.copy(), UpdateLog(prior.copy())
    boxes = [(np.array([0.1, 0.1]), np.array([0.3, 0.35, 0.35]), np.eye(3), np.array([-0.45, 0, 0])),
             (np.array([0.1, 0.1]), np.array([0.2, 0.35, 0.35]), np.eye(3), np.array([-0.05, 0, 0]))]
    changed = []
    for index, params in enumerate(boxes):
        carve_into(sdf, grid, params, owner, index)
        changed.append(owner == index)
        log.add(owner, grid, params, index)
    # Brute force: the updater set of every voxel, counted over the sphere.
    pts = grid.centers().reshape(grid.shape + (3,))
    for center, radius in (((-0.2, 0.0, 0.0), 0.12), ((-0.3, 0.1, 0.0), 0.2), ((0.6, 0, 0), 0.1)):
        ball = np.sum((pts - np.array(center)) ** 2, axis=-1) <= radius ** 2
        expected = {}
        for v in zip(*np.nonzero(ball)):
            members = frozenset(({7} if prior[v] >= 0 else set())
                                | {i for i in (0, 1) if changed[i][v]})
            if members:
                expected[members] = expected.get(members, 0) + 1
        voxels, groups = log.sphere(grid, np.array(center), radius)
        assert voxels == np.count_nonzero(ball)
        assert dict(groups) == expected
    groups = dict(log.sphere(grid, np.array([-0.2, 0.0, 0.0]), 0.12)[1])
    assert frozenset({0, 1}) in groups  # the last carver alone would lose 0 here
    assert log.sphere(grid, np.array([0.6, 0.0, 0.0]), 0.1)[1] == ()


def _three_parts(grid):
    R = sq.rotation_from_increment(np.eye(3), np.array([0.0, 0.0, 0.4]))
    return _field(grid, [
        (np.array([0.3, 0.3]), np.array([0.5, 0.3, 0.3]), np.eye(3), np.array([-0.2, 0, 0])),
        (np.array([1.0, 1.0]), np.full(3, 0.3), np.eye(3), np.array([0.45, 0.1, 0])),
        (np.array([0.5, 0.5]), np.array([0.3, 0.1, 0.1]), R, np.array([-0.2, 0.4, 0.1]))])


def test_fill_history_names_earlier_stages_and_every_earlier_fill_primitive():
    grid = Grid(40)
    sdf = _three_parts(grid).astype(np.float32)
    owner = np.full(grid.shape, -1, np.int32)
    block = (np.array([0.3, 0.3]), np.array([0.45, 0.28, 0.28]), np.eye(3), np.array([-0.2, 0, 0]))
    carve_into(sdf, grid, block, owner, 0)  # an earlier stage's primitive 0
    res = carving_fill(sdf, grid, FillConfig(), owner=owner, start_index=1)
    assert res.attempts[0].primitive == 1
    named = [set().union(*(g for g, _ in a.sphere_groups)) for a in res.attempts]
    assert any(0 in n for n in named)
    assert any(n - {0} for n in named[1:])  # later spheres see this fill's own carving
    assert any(len(g) > 1 for a in res.attempts for g, _ in a.sphere_groups)


def test_post_hoc_pruning_of_an_in_loop_history_agrees_with_the_loop():
    # In-loop pruning skips some candidates; classifying its packed history afterwards
    # with the same thresholds gives every kept primitive the loop's category.
    grid = Grid(40)
    res = carving_fill(_three_parts(grid), grid, FillConfig(prune=PruneConfig()))
    assert any(a.pruned for a in res.attempts)
    history = FillHistory.from_attempts(res.attempts, res.unfilled)
    cats, kept = prune_history(history, set(), grid.voxel, PruneConfig())
    accepted = {a.primitive: a.category for a in res.attempts if a.accepted}
    assert cats == accepted
    assert kept == set(accepted)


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


def test_the_kept_components_choose_as_a_labelling_of_the_whole_grid_does():
    # The fill relabels only the components a carve or a skip touched; after each of a
    # run of random carves and skipped balls it must pick the component (and its deepest
    # voxel) that labelling the whole interior picks: largest, deepest, first in raster.
    grid = Grid(40)
    sdf = shapes.union_sdf(grid.centers(), shapes.table() + shapes.snowman())[0]
    carved = sdf.reshape(grid.shape).astype(np.float32)
    skip = np.zeros(grid.shape, bool)
    cfg = FillConfig(min_component_voxels=5, min_radius=0.5)
    kept = fill._Interior(carved, skip)
    rng = np.random.default_rng(3)
    for step in range(40):
        lo, hi, inside, labels, size, depth = interior_components(carved, skip)
        ok = np.flatnonzero((size >= 5) & (depth >= 0.5 * grid.voxel))
        got = kept.next(cfg, grid.voxel)
        if not len(ok):
            assert got is None
            break
        best = ok[np.lexsort((ok, -depth[ok], -size[ok]))[0]]
        local = np.nonzero(labels == best)
        want = tuple(i + l for i, l in zip(local, lo))
        assert all(np.array_equal(a, b) for a, b in zip(got[0], want))
        assert got[2] == float(depth[best])
        if step % 2:  # carve a random box-like superquadric
            params = shapes.part([0.3, 0.3], rng.uniform(0.05, 0.3, 3), rng.uniform(-0.8, 0.8, 3))
            carve_into(carved, grid, params)
            kept.changed(*carve_box(grid, params))
        else:  # skip a ball around the chosen component's deepest voxel
            idx, center, radius = got
            pts = grid.point_of(np.stack(idx, axis=1))
            ball = np.sum((pts - center) ** 2, axis=1) <= (radius + grid.voxel) ** 2
            where = tuple(i[ball] for i in idx)
            skip[where] = True
            kept.changed([w.min() for w in where], [w.max() + 1 for w in where])


def test_min_new_share_asks_a_share_of_the_whole_shape_including_what_was_carved_before():
    grid = Grid(40)
    big = (np.array([0.2, 0.2]), np.array([0.5, 0.4, 0.4]), np.eye(3), np.array([-0.3, 0, 0]))
    ball = (np.array([1.0, 1.0]), np.full(3, 0.15), np.eye(3), np.array([0.6, 0, 0]))
    sdf = _field(grid, [big, ball])
    share = np.count_nonzero(_field(grid, [ball]) < 0) / np.count_nonzero(sdf < 0)
    assert share < 0.05  # the ball is a small part of the shape
    assert len(carving_fill(sdf, grid, FillConfig()).primitives) == 2
    assert len(carving_fill(sdf, grid, FillConfig(min_new_share=0.5 * share)).primitives) == 2
    alone = carving_fill(sdf, grid, FillConfig(min_new_share=1.5 * share))
    assert len(alone.primitives) == 1 and alone.primitives[0][3][0] < 0  # the box alone
    # With the box carved by an earlier stage, the ball is all that is left of the interior,
    # yet the share is still of the whole shape's: it stays too small.
    carved, owner = sdf.copy(), np.full(grid.shape, -1, np.int32)
    carve_into(carved, grid, big, owner, 0)
    assert carving_fill(carved, grid, FillConfig(min_new_share=1.5 * share), owner=owner,
                        start_index=1).primitives == []
    assert len(carving_fill(carved, grid, FillConfig(min_new_share=0.5 * share), owner=owner,
                            start_index=1).primitives) == 1
