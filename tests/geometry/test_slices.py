import numpy as np
import pytest

from lightsq.geometry.grid import Grid
from lightsq.geometry.slices import (Plane, saliency_planes, saliency_scores, second_difference,
                                     slice_areas, slice_components, uniform_planes)


def _dumbbell(grid, c=0.5, R=0.3, r=0.08):
    """Two spheres at x = +-c joined by a thin bar along x; returns (sdf, junction faces)."""
    P = grid.centers().reshape(grid.shape + (3,))
    d1 = np.linalg.norm(P - [-c, 0, 0], axis=-1) - R
    d2 = np.linalg.norm(P - [c, 0, 0], axis=-1) - R
    bar = np.maximum(np.linalg.norm(P[..., 1:], axis=-1) - r, np.abs(P[..., 0]) - c)
    sdf = np.minimum(np.minimum(d1, d2), bar)
    xj = np.sqrt(R ** 2 - r ** 2)                       # where sphere surface meets the bar
    faces = [(-c + xj + 1) / grid.voxel, (c - xj + 1) / grid.voxel]
    return sdf, faces


def test_dumbbell_planes_at_the_sphere_bar_junctions():
    g = Grid(64)
    sdf, faces = _dumbbell(g)
    planes = saliency_planes(sdf, g)
    xs = [p for p in planes if p.axis == 0]
    best = sorted(xs, key=lambda p: -p.score)[:2]
    assert len(best) == 2
    got = sorted(p.index for p in best)
    assert abs(got[0] - faces[0]) <= 2 and abs(got[1] - faces[1]) <= 2
    # the junctions outrank every other x-plane
    assert min(p.score for p in best) > max([p.score for p in xs if p not in best], default=0)


def test_step_is_localised_on_the_step_face():
    # a thin post (x 20..23) standing under a wide slab: A(z) steps up at z = 30
    g = Grid(48)
    m = np.zeros(g.shape, bool)
    m[20:24, 20:24, 8:30] = True
    m[8:40, 8:40, 30:38] = True
    sdf = np.where(m, -1.0, 1.0)
    zs = [p for p in saliency_planes(sdf, g) if p.axis == 2]
    assert zs and zs[0].index == 30                    # best z-plane, exactly on the step
    unrefined = [p for p in saliency_planes(sdf, g, refine=0) if p.axis == 2]
    assert unrefined[0].index != 30                    # the raw kernel peak is off the step


def test_a_step_above_a_tapering_side_can_win_the_localisation():
    # A head (sphere) tapering into a hat (slab) sunk onto it: the area shrinks slice by
    # slice towards the hat, then jumps. The kink walk follows the taper; with
    # refine_steps the plane goes on the jump.
    g = Grid(64)
    P = g.centers().reshape(g.shape + (3,))
    head = np.linalg.norm(P - [0, 0, -0.1], axis=-1) - 0.45
    hat = np.max(np.abs(P - [0, 0, 0.35]) - [0.42, 0.42, 0.12], axis=-1)
    sdf = np.minimum(head, hat)
    a = slice_areas(sdf < 0, 2).astype(float)
    step = 39                                           # first slice of the hat
    assert a[step] > 1.5 * a[step - 1] and a[step - 1] < a[step - 2] < a[step - 3]
    walk = [p for p in saliency_planes(sdf, g) if p.axis == 2]
    steps = [p for p in saliency_planes(sdf, g, refine_steps=True) if p.axis == 2]
    assert walk and walk[0].index != step
    assert steps and steps[0].index == step


def test_convex_shapes_get_no_planes():
    g = Grid(48)
    P = g.centers().reshape(g.shape + (3,))
    sphere = np.linalg.norm(P - 0.05, axis=-1) - 0.6
    box = np.max(np.abs(P) - [0.5, 0.3, 0.7], axis=-1)
    assert saliency_planes(sphere, g) == []
    assert saliency_planes(box, g) == []


def test_k_spacing_and_per_axis():
    g = Grid(64)
    rng = np.random.default_rng(0)
    # a noisy stack of boxes of random widths along every axis: many salient slices
    m = np.zeros(g.shape, bool)
    for _ in range(30):
        lo = rng.integers(4, 40, 3)
        m[tuple(slice(a, a + int(rng.integers(4, 20))) for a in lo)] = True
    sdf = np.where(m, -1.0, 1.0)
    planes = saliency_planes(sdf, g, k=4, min_spacing=0.1)
    spacing = round(0.1 / g.voxel)
    for a in range(3):
        idx = sorted(p.index for p in planes if p.axis == a)
        assert len(idx) <= 4
        assert all(j - i >= spacing for i, j in zip(idx, idx[1:]))
    assert len(planes) > 4
    assert [p.score for p in planes] == sorted((p.score for p in planes), reverse=True)
    overall = saliency_planes(sdf, g, k=4, per_axis=False)
    assert len(overall) == 4
    assert overall[0].score == planes[0].score


def test_candidates_cut_through_the_shape():
    g = Grid(48)
    sdf, _ = _dumbbell(g)
    interior = sdf < 0
    for p in saliency_planes(sdf, g, margin=3) + uniform_planes(sdf, g):
        area = slice_areas(interior, p.axis)
        assert area[:p.index].sum() > 0 and area[p.index:].sum() > 0
    for p in saliency_planes(sdf, g, margin=3):
        occ = np.nonzero(slice_areas(interior, p.axis))[0]
        assert p.index - occ[0] >= 3 and occ[-1] + 1 - p.index >= 3


def test_second_difference_is_the_papers_formula():
    a = np.random.default_rng(1).integers(0, 50, 20).astype(float)
    m = second_difference(a)
    A = lambda i: a[i] if 0 <= i < len(a) else 0.0   # noqa: E731
    ref = [sum(A(i - j) + A(i + j) for j in (1, 2, 3)) - 2 * (A(i - 1) + A(i) + A(i + 1))
           for i in range(len(a))]
    assert np.allclose(m, ref)


def test_components_count_and_delta_n_on_a_u():
    g = Grid(32)
    m = np.zeros(g.shape, bool)
    m[4:28, 10:20, 4:10] = True          # base
    m[4:9, 10:20, 10:26] = True          # two prongs
    m[23:28, 10:20, 10:26] = True
    n = slice_components(m, 2)
    assert list(n[4:10]) == [1] * 6 and list(n[10:26]) == [2] * 16 and n[26] == 0
    t = saliency_scores(np.where(m, -1.0, 1.0))
    assert t.count_term[2, 10] == 1.0 and t.count_term[2, 11] == 0.0
    assert t.components[2, 12] == 2


def test_plane_side_convention():
    g = Grid(16)
    p = Plane(axis=1, index=5, position=-1 + g.voxel * 5)
    idx = np.argwhere(np.ones(g.shape, bool))
    side = p.side(idx)
    assert np.array_equal(side, idx[:, 1] >= 5)
    assert np.array_equal(side, p.side_of_points(g.point_of(idx)))


def test_uniform_planes_are_evenly_spread():
    g = Grid(64)
    m = np.zeros(g.shape, bool)
    m[10:50, 20:30, 5:60] = True
    planes = uniform_planes(np.where(m, -1.0, 1.0), g, n_per_axis=3)
    xs = [p.index for p in planes if p.axis == 0]
    assert xs == [20, 30, 40]
    assert len([p for p in planes if p.axis == 1]) == 3
    assert all(p.score == 0.0 for p in planes)


def test_bad_options_raise():
    with pytest.raises(ValueError):
        saliency_scores(np.ones((8, 8, 8)), sign="nope")
    with pytest.raises(ValueError):
        saliency_scores(np.ones((8, 8, 8)), normalize="nope")
