import numpy as np
import pytest
from scipy import ndimage

from lightsq import shapes
from lightsq.geometry.convexity import PartHull, _hull_mask, concavity, concavity_terms
from lightsq.geometry.voxelparts import crop, surface_offsets
from lightsq.geometry.grid import Grid
from lightsq.geometry.mcts import convex_split, greedy_split, single_part
from lightsq.geometry.slices import Plane, saliency_planes

THR = 0.05


def _plane(g, axis, index):
    return Plane(axis, index, -1.0 + g.voxel * index)


def _l_shape(g):
    m = np.zeros(g.shape, bool)
    m[8:40, 16:32, 8:16] = True          # foot along x
    m[8:16, 16:32, 8:40] = True          # upright along z
    return m


def _u_shape(g):
    m = np.zeros(g.shape, bool)
    m[10:54, 20:40, 10:18] = True        # base along x
    m[10:18, 20:40, 10:40] = True        # prongs along z
    m[46:54, 20:40, 10:40] = True
    return m


def _parts(labels):
    return [labels == p for p in range(labels.max() + 1)]


def _check_partition(labels, interior):
    assert labels.dtype == np.int32
    assert np.array_equal(labels >= 0, interior)
    for part in _parts(labels):
        assert part.any()
        assert ndimage.label(part, structure=np.ones((3, 3, 3)))[1] == 1


# --- concavity ---------------------------------------------------------------------------

def test_concavity_of_convex_bodies_is_zero():
    g = Grid(48)
    P = np.mgrid[:48, :48, :48].transpose(1, 2, 3, 0).astype(float)
    box = np.zeros(g.shape, bool)
    box[5:30, 10:20, 3:40] = True
    sphere = np.linalg.norm(P - 23.3, axis=-1) < 15.2
    rot = np.abs((P[..., 0] - 24) * 0.8 + (P[..., 1] - 24) * 0.6) < 6
    rot &= np.abs(-(P[..., 0] - 24) * 0.6 + (P[..., 1] - 24) * 0.8) < 15
    rot &= np.abs(P[..., 2] - 24) < 10
    for m in (box, sphere, rot):
        t = concavity_terms(m, voxel=g.voxel)
        assert t.hull_voxels == t.n_voxels and concavity(m, voxel=g.voxel) == 0.0
    assert concavity(np.argwhere(box), voxel=g.voxel) == 0.0      # index form


def test_digitised_random_polytopes_are_exactly_convex():
    # S = K ∩ Z^3 with K convex has CH(S) ∩ Z^3 = S: the hull count finds no deficit
    rng = np.random.default_rng(0)
    P = np.mgrid[:32, :32, :32].transpose(1, 2, 3, 0).astype(float)
    for _ in range(12):
        m = np.ones((32, 32, 32), bool)
        for _ in range(int(rng.integers(4, 12))):
            n = rng.normal(size=3)
            m &= (P - 15.5 + rng.normal(size=3)) @ (n / np.linalg.norm(n)) < rng.uniform(4, 13)
        t = concavity_terms(m)
        assert t.hull_voxels == t.n_voxels and t.hausdorff == 0.0


def test_volume_bound_is_a_lower_bound():
    from lightsq.geometry.convexity import PartHull
    from lightsq.geometry.voxelparts import crop
    g = Grid(48)
    for m in (_l_shape(g), _u_shape(Grid(64))):
        ph = PartHull(crop(m)[1], g.voxel)
        assert 0 < ph.lower_bound() <= ph.terms().value()


def test_concavity_of_an_l_is_above_threshold():
    g = Grid(48)
    L = _l_shape(g)
    t = concavity_terms(L, voxel=g.voxel)
    assert t.hull_voxels > t.n_voxels and 0.2 < t.ratio < 0.5
    # the far corner of the hull's diagonal face lies ~11 voxels from the L
    assert 8 * g.voxel < t.hausdorff < 14 * g.voxel
    assert concavity(L, voxel=g.voxel) > 4 * THR
    # a flat (one voxel thick) L plate is concave too, and a box plate is not
    assert concavity(L[:, 20:21, :], voxel=g.voxel) > THR
    plate = np.zeros((20, 1, 12), bool)
    plate[2:18, 0, 1:11] = True
    assert concavity(plate) == 0.0


def test_hausdorff_term_is_exact_on_a_large_part():
    # a box of 60 x 50 x 40 voxels: the farthest hull lattice point by scipy's transform
    rng = np.random.default_rng(3)
    part = ndimage.uniform_filter(rng.random((60, 50, 40)), 7) > 0.5
    part = ndimage.label(part, structure=np.ones((3, 3, 3)))[0] == 1
    _, m = crop(part)
    deficit = (_hull_mask(m) | m) & ~m
    want = ndimage.distance_transform_edt(~m)[deficit].max()
    assert concavity_terms(part, voxel=0.02).hausdorff == pytest.approx(want * 0.02, rel=1e-12)
    assert m.size > 100_000 and PartHull(m, 0.02).n_deficit == deficit.sum()


@pytest.mark.parametrize("part", [
    np.zeros((0, 3), int),
    np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]]),
    np.array([[i, 2, 3] for i in range(10)]),                         # a line
    np.array([[i, i, i] for i in range(8)] + [[i, i, i + 1] for i in range(8)]),  # tilted plane
    np.zeros((5, 5, 5), bool),
])
def test_degenerate_parts_have_zero_concavity(part):
    assert concavity(part) == 0.0


def test_concavity_scales_with_the_voxel():
    g = Grid(48)
    L = _l_shape(g)
    assert concavity(L, voxel=0.04) == pytest.approx(2 * concavity(L, voxel=0.02))


# --- surface term ------------------------------------------------------------------------

def _box_sdf(X, half):
    q = np.abs(X) - half
    return np.linalg.norm(np.maximum(q, 0), axis=-1) + np.minimum(q.max(axis=-1), 0)


def _snowman_sdf(g):
    """The snowman's SDF in its normalized frame and, per voxel, the part it belongs to."""
    P = g.centers().reshape(-1, 3)
    centre, half = np.array([0.0, 0.0, 0.1]), 1.08
    sdf, per = shapes.union_sdf(centre + half * P, shapes.snowman())
    return (sdf / half).reshape(g.shape), per.argmin(axis=1).reshape(g.shape)


def test_surface_points_lie_on_the_zero_level_set():
    g = Grid(48)
    c = np.array([0.03, -0.05, 0.02])
    sdf = np.linalg.norm(g.centers().reshape(*g.shape, 3) - c, axis=-1) - 0.61
    S = surface_offsets(sdf, g.voxel)
    on = np.isfinite(S[..., 0])
    inside = sdf < 0
    assert np.array_equal(on, inside & ~ndimage.binary_erosion(inside))   # 6-neighbours
    q = g.point_of(np.argwhere(on)) + g.voxel * S[on]
    assert np.abs(np.linalg.norm(q - c, axis=1) - 0.61).max() < 1e-3 * g.voxel


def test_surface_term_leaves_convex_bodies_near_zero():
    g = Grid(48)
    P = g.centers().reshape(*g.shape, 3) - [0.03, -0.05, 0.02]
    t = 0.5
    R = np.array([[np.cos(t), -np.sin(t), 0], [np.sin(t), np.cos(t), 0], [0, 0, 1]])
    for sdf in (np.linalg.norm(P, axis=-1) - 0.61, _box_sdf(P, [0.5, 0.3, 0.7]),
                _box_sdf(P @ R, [0.55, 0.2, 0.6])):
        terms = concavity_terms(sdf < 0, voxel=g.voxel, surface=surface_offsets(sdf, g.voxel))
        assert terms.surface < 0.1 * g.voxel and terms.value() < 0.1 * g.voxel


def test_surface_term_sees_the_crease_under_a_hat():
    # lattice points miss ~2 voxels of a sharp crease: head + hat passes the digital test
    g = Grid(64)
    sdf, own = _snowman_sdf(g)
    top = (sdf < 0) & (own >= 2)
    assert concavity(top, voxel=g.voxel) < THR
    assert concavity(top, voxel=g.voxel, surface=surface_offsets(sdf, g.voxel)) > THR


def test_rim_left_by_a_cut_a_voxel_off_a_junction_is_not_charged():
    from lightsq.geometry.convexity import _surface_depth
    from lightsq.geometry.voxelparts import box_slices, crop, cut_faces
    g = Grid(64)
    sdf, own = _snowman_sdf(g)
    S = surface_offsets(sdf, g.voxel)
    inside = sdf < 0
    head = inside & (own == 2)
    first = np.argwhere(head)[:, 2].min()          # first - 1 is the junction's layer
    part = inside & ((own == 2) | (own == 1)) & (np.arange(64) >= first - 2)
    lo, mask = crop(part)
    cut = cut_faces(lo, mask, inside)
    assert _surface_depth(mask, S[box_slices(lo, mask.shape)], cut, band=0) * g.voxel > THR
    assert concavity(part, voxel=g.voxel, surface=S, interior=inside) < THR
    assert concavity(part, voxel=g.voxel, surface=S) > THR    # as a whole shape: a real crease


def test_cut_faces_are_where_the_part_meets_the_rest_of_the_shape():
    from lightsq.geometry.voxelparts import crop, cut_faces
    shape = np.zeros((30, 12, 12), bool)
    shape[2:12, 2:10, 2:10] = True                 # two boxes joined by a 2-voxel neck
    shape[18:28, 2:10, 2:10] = True
    shape[12:18, 5:7, 5:7] = True
    part = shape.copy()
    part[15:] = False                              # cut across the neck
    lo, mask = crop(part)
    cut = cut_faces(lo, mask, shape)
    # the neck's last layer, although every voxel of it also touches the outside
    assert np.array_equal(np.argwhere(cut) + lo, np.argwhere(part & np.roll(shape & ~part, -1, 0)))
    assert cut.sum() == 4 and not cut_faces(*crop(shape), shape).any()


def test_the_second_pass_leaves_parts_without_a_missed_crease_alone():
    g = Grid(48)
    P = g.centers().reshape(*g.shape, 3)
    L = _l_shape(g)
    lo, hi = g.point_of([8, 16, 8]) - g.voxel / 2, g.point_of([39, 31, 15]) + g.voxel / 2
    lo2, hi2 = g.point_of([8, 16, 8]) - g.voxel / 2, g.point_of([15, 31, 39]) + g.voxel / 2
    sdf = np.minimum(_box_sdf(P - (lo + hi) / 2, (hi - lo) / 2),
                     _box_sdf(P - (lo2 + hi2) / 2, (hi2 - lo2) / 2))
    assert np.array_equal(sdf < 0, L)
    planes = [_plane(g, 0, i) for i in range(12, 40, 4)] + [_plane(g, 2, i) for i in range(12, 40, 4)]
    plain = convex_split(L, g, planes, threshold=THR)
    assert np.array_equal(convex_split(L, g, planes, threshold=THR,
                                       surface=surface_offsets(sdf, g.voxel)), plain)


def _head_and_hat(g):
    """The snowman's head + hat, its SDF and parts, and a plane on every inner z face."""
    sdf, own = _snowman_sdf(g)
    top = (sdf < 0) & (own >= 2)
    zs = np.argwhere(top)[:, 2]
    return sdf, own, top, [_plane(g, 2, i) for i in range(zs.min() + 4, zs.max() - 3)]


def test_max_parts_counts_both_passes():
    g = Grid(64)
    sdf, _, top, planes = _head_and_hat(g)
    lab = convex_split(top, g, planes, threshold=THR, max_parts=1,
                       surface=surface_offsets(sdf, g.voxel))
    assert lab.max() + 1 == 1


def test_split_with_the_surface_term_takes_the_hat_off_the_head():
    g = Grid(64)
    sdf, own, top, planes = _head_and_hat(g)
    assert convex_split(top, g, planes, threshold=THR).max() + 1 == 1
    lab = convex_split(top, g, planes, threshold=THR, surface=surface_offsets(sdf, g.voxel))
    _check_partition(lab, top)
    assert lab.max() + 1 == 2
    for p in _parts(lab):
        assert np.bincount(own[p]).max() >= 0.9 * p.sum()       # each part is head or hat


# --- convex split ------------------------------------------------------------------------

def test_l_shape_splits_into_two_convex_parts_at_the_corner():
    g = Grid(48)
    L = _l_shape(g)
    planes = saliency_planes(np.where(L, -1.0, 1.0), g)
    a = convex_split(L, g, planes, threshold=THR)
    b = convex_split(L, g, planes, threshold=THR)
    assert np.array_equal(a, b)
    _check_partition(a, L)
    assert a.max() + 1 == 2
    for part in _parts(a):
        assert concavity(part, voxel=g.voxel) <= THR
    # the cut is the corner's face: x = 16 (upright | foot) or z = 16 (foot | upright)
    x_cut = a[8:16, 16:32, 8:40].max() == a[8:16, 16:32, 8:40].min() and \
        a[16:40, 16:32, 8:16].max() == a[16:40, 16:32, 8:16].min()
    z_cut = a[8:40, 16:32, 8:16].max() == a[8:40, 16:32, 8:16].min() and \
        a[8:16, 16:32, 16:40].max() == a[8:16, 16:32, 16:40].min()
    assert x_cut or z_cut


def test_lookahead_escapes_the_greedy_trap_on_a_u():
    # Only vertical cuts are offered: through the middle of the base, or at either prong.
    # Greedy takes the middle (two small L's beat one prong + a big L), then must cut both
    # L's: 4 parts. Looking two cuts ahead finds prong | base | prong: 3 parts.
    g = Grid(64)
    U = _u_shape(g)
    planes = [_plane(g, 0, 32), _plane(g, 0, 18), _plane(g, 0, 46)]
    greedy = greedy_split(U, g, planes, threshold=THR)
    deep = convex_split(U, g, planes, threshold=THR, max_depth=2, iterations=30)
    _check_partition(greedy, U)
    _check_partition(deep, U)
    worst = lambda lab: max(concavity(p, voxel=g.voxel) for p in _parts(lab))  # noqa: E731
    assert worst(greedy) <= THR and worst(deep) <= THR
    assert greedy.max() + 1 == 4
    assert deep.max() + 1 == 3
    # the greedy first cut really is the middle one: its two halves are separate parts
    assert greedy[31, 30, 12] != greedy[32, 30, 12]
    assert deep[31, 30, 12] == deep[32, 30, 12]


def test_disconnected_pieces_are_separate_parts():
    g = Grid(32)
    m = np.zeros(g.shape, bool)
    m[2:10, 2:10, 2:10] = True
    m[20:30, 4:8, 4:8] = True
    m[12:14, 20:30, 20:30] = True
    one = single_part(m)
    _check_partition(one, m)
    assert one.max() + 1 == 3
    assert [int((one == p).sum()) for p in range(3)] == [512, 200, 160]   # largest first
    split = convex_split(m, g, [_plane(g, 0, 15)], threshold=THR)
    assert np.array_equal(split, one)                 # all convex: nothing to cut
    assert single_part(np.zeros(g.shape, bool)).max() == -1


def test_slivers_and_part_budget_are_respected():
    g = Grid(48)
    m = np.zeros(g.shape, bool)
    m[8:16, 16:32, 8:40] = True          # upright, 4096 voxels
    m[16:20, 16:32, 8:16] = True         # a short foot, 512 voxels
    assert concavity(m, voxel=g.voxel) > THR
    corner = [_plane(g, 0, 16)]
    assert convex_split(m, g, corner, threshold=THR, min_part_voxels=64).max() + 1 == 2
    assert convex_split(m, g, corner, threshold=THR, min_part_voxels=600).max() + 1 == 1
    U = _u_shape(Grid(64))
    planes = [_plane(Grid(64), 0, i) for i in (18, 32, 46)]
    assert greedy_split(U, Grid(64), planes, threshold=THR, max_parts=2).max() + 1 == 2
    assert convex_split(U, Grid(64), planes, threshold=THR, max_parts=2).max() + 1 == 2


def test_a_small_fragment_stays_with_what_it_touches_across_the_cut():
    g = Grid(48)
    m = np.zeros(g.shape, bool)
    m[16:40, 8:16, 8:40] = True          # wall
    m[4:16, 8:16, 8:16] = True           # foot on the negative side of x = 16
    m[13:16, 8:16, 36:40] = True         # 96-voxel lip of the wall's top, also at x < 16
    lab = convex_split(m, g, [_plane(g, 0, 16)], threshold=THR, min_part_voxels=125)
    _check_partition(lab, m)
    assert lab.max() + 1 == 2
    assert lab[14, 10, 38] == lab[30, 10, 30] != lab[8, 10, 10]


def test_no_planes_or_empty_input():
    g = Grid(32)
    L = _l_shape(Grid(48))[:32, :32, :32]
    assert np.array_equal(convex_split(L, g, []), single_part(L))
    assert convex_split(np.zeros(g.shape, bool), g, [_plane(g, 0, 5)]).max() == -1


def test_seed_is_the_only_source_of_randomness():
    g = Grid(64)
    U = _u_shape(g)
    planes = [_plane(g, 0, 32), _plane(g, 0, 18), _plane(g, 0, 46), _plane(g, 2, 18)]
    runs = [convex_split(U, g, planes, threshold=THR, seed=s) for s in (3, 3)]
    assert np.array_equal(*runs)
