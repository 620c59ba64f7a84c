import numpy as np
import pytest

from lightsq.geometry.curvature import mean_curvature, surface_voxels
from lightsq.geometry.grid import Grid
from lightsq.geometry.merge import adaptive_merge, no_merge

G = Grid(64)
P = G.centers().reshape(*G.shape, 3)
X = P[..., 0]


def box_sdf(c, h):
    q = np.abs(P - np.asarray(c)) - np.asarray(h)
    return np.linalg.norm(np.maximum(q, 0), axis=-1) + np.minimum(q.max(-1), 0)


def rod_x_sdf(cx, half_length, r):
    d = np.stack([np.linalg.norm(P[..., 1:], axis=-1) - r, np.abs(X - cx) - half_length], -1)
    return np.linalg.norm(np.maximum(d, 0), axis=-1) + np.minimum(d.max(-1), 0)


def dumbbell(r=0.06):
    """Two cubes (half-size 0.3, centres x = +-0.5) joined by a rod of radius ``r``."""
    a, b = box_sdf((-0.5, 0, 0), (0.3, 0.3, 0.3)), box_sdf((0.5, 0, 0), (0.3, 0.3, 0.3))
    sdf = np.minimum(np.minimum(a, b), rod_x_sdf(0.0, 0.25, r))
    labels = np.where(sdf < 0, np.digitize(X, [-0.2, 0.2]), -1).astype(np.int32)
    return labels, sdf


def test_mean_curvature_of_sphere_and_plane():
    sdf = np.linalg.norm(P, axis=-1) - 0.5
    H = mean_curvature(sdf, G.voxel)
    skin = surface_voxels(sdf < 0)
    # surface voxels sit within one voxel inside: 1/R .. 1/(R - V)
    assert 1 / 0.5 < np.median(H[skin]) < 1 / (0.5 - G.voxel)
    slab = box_sdf((0, 0, 0), (2, 2, 0.3))  # faces z = +-0.3 (and the grid's sides)
    Hs = mean_curvature(slab, G.voxel)
    faces = surface_voxels(slab < 0)[4:-4, 4:-4]
    assert faces.sum() == 2 * 56 * 56 and np.abs(Hs[4:-4, 4:-4][faces]).max() < 0.05


def test_surface_voxels_is_the_inner_skin():
    inside = np.zeros((6, 6, 6), bool)
    inside[1:5, 1:5, 1:5] = True
    skin = surface_voxels(inside)
    assert skin.sum() == 4 ** 3 - 2 ** 3 and not skin[2:4, 2:4, 2:4].any()
    assert surface_voxels(np.ones((3, 3, 3), bool)).sum() == 26  # the grid edge is outside


def test_box_cut_in_two_is_rejoined():
    sdf = box_sdf((0, 0, 0), (0.6, 0.35, 0.3))
    labels = np.where(sdf < 0, (X > 0.1).astype(np.int32), -1)
    _, g0 = no_merge(labels, sdf, G)
    e = g0.edges[0, 1]
    assert e["s_vol"] == pytest.approx(1.0, abs=1e-9)  # corner hull: exactly the box
    assert e["s_curv"] > 0.95 and e["curv_faces"] > 0
    new, graph = adaptive_merge(labels, sdf, G)
    assert graph.number_of_nodes() == 1 and graph.number_of_edges() == 0
    assert np.array_equal(new == 0, sdf < 0) and np.all(new[sdf >= 0] == -1)
    assert graph.nodes[0]["voxels"] == int((sdf < 0).sum())
    assert graph.nodes[0]["parts"] == [0, 1]


def test_box_cut_in_three_merges_through_updated_scores():
    sdf = box_sdf((0, 0, 0), (0.6, 0.35, 0.3))
    labels = np.where(sdf < 0, np.digitize(X, [-0.25, 0.3]), -1).astype(np.int32)
    new, graph = adaptive_merge(labels, sdf, G)
    assert graph.number_of_nodes() == 1 and graph.nodes[0]["parts"] == [0, 1, 2]
    assert set(np.unique(new)) == {-1, 0}


def test_l_shape_has_lower_volume_score():
    sdf = np.minimum(box_sdf((-0.3, 0, 0), (0.3, 0.3, 0.3)),
                     box_sdf((0.3, -0.15, 0), (0.3, 0.15, 0.3)))
    labels = np.where(sdf < 0, (X > 0).astype(np.int32), -1)
    _, graph = no_merge(labels, sdf, G)
    # exact value: (0.216 + 0.108) / (0.432 - 0.054) = 6/7
    assert graph.edges[0, 1]["s_vol"] == pytest.approx(6 / 7, abs=0.02)
    assert graph.edges[0, 1]["s_vol"] < 0.9


def test_thin_neck_keeps_the_boxes_apart():
    labels, sdf = dumbbell()
    _, g0 = no_merge(labels, sdf, G)
    for edge in [(0, 1), (1, 2)]:
        assert g0.edges[edge]["s_curv"] < 0.6  # convex rod against a flat face
    new, graph = adaptive_merge(labels, sdf, G)
    box_a, box_b = new[labels == 0], new[labels == 2]
    assert len(set(box_a)) == 1 and len(set(box_b)) == 1
    assert box_a[0] != box_b[0] and graph.number_of_nodes() >= 2
    # It is the curvature term that keeps them apart: without it everything merges.
    _, blind = adaptive_merge(labels, sdf, G, h_max=1e9)
    assert blind.number_of_nodes() == 1


def test_interior_interface_counts_as_continuous():
    sdf = box_sdf((0, 0, 0), (0.6, 0.6, 0.6))
    core = (np.abs(P) < 0.3).all(-1)
    labels = np.where(sdf < 0, core.astype(np.int32), -1)
    _, g0 = no_merge(labels, sdf, G)
    assert g0.edges[0, 1]["curv_faces"] == 0 and g0.edges[0, 1]["s_curv"] == 1.0
    assert g0.edges[0, 1]["s_vol"] == pytest.approx(1.0, abs=1e-9)
    assert adaptive_merge(labels, sdf, G)[1].number_of_nodes() == 1


def test_relabelling_is_deterministic_and_compact():
    labels, sdf = dumbbell()
    ids = np.array([7, 3, 12])  # gappy, out of order
    weird = np.where(labels >= 0, ids[np.maximum(labels, 0)], -1).astype(np.int32)
    new1, g1 = adaptive_merge(weird, sdf, G)
    new2, g2 = adaptive_merge(weird.copy(), sdf.copy(), G)
    assert new1.dtype == np.int32 and np.array_equal(new1, new2)
    assert sorted(g1.nodes) == list(range(g1.number_of_nodes()))
    assert set(np.unique(new1)) == set(range(-1, g1.number_of_nodes()))
    assert np.array_equal(new1 == -1, labels == -1)
    # numbered by ascending smallest original label: the rod (3) comes first
    assert g1.nodes[0]["parts"][0] == 3
    assert [g1.nodes[q]["parts"] for q in g1] == [g2.nodes[q]["parts"] for q in g2]
    for _, _, d in g1.edges(data=True):
        assert d["score"] == pytest.approx(0.4 * d["s_curv"] + 0.6 * d["s_vol"])


def test_no_merge_returns_labels_and_adjacency():
    labels, sdf = dumbbell()
    new, graph = no_merge(labels)
    assert np.array_equal(new, labels)
    assert sorted(graph.edges) == [(0, 1), (1, 2)]
    assert sum(d["voxels"] for _, d in graph.nodes(data=True)) == int((labels >= 0).sum())
    assert all(d["faces"] > 0 for *_, d in graph.edges(data=True))
    new_s, graph_s = no_merge(labels, sdf, G)
    assert np.array_equal(new_s, labels) and sorted(graph_s.edges) == [(0, 1), (1, 2)]


def test_empty_and_single_part():
    sdf = box_sdf((0, 0, 0), (0.3, 0.3, 0.3))
    empty = np.full(G.shape, -1, np.int32)
    new, graph = adaptive_merge(empty, sdf, G)
    assert graph.number_of_nodes() == 0 and np.all(new == -1)
    one = np.where(sdf < 0, 5, -1).astype(np.int32)
    new, graph = adaptive_merge(one, sdf, G)
    assert graph.number_of_nodes() == 1 and np.array_equal(new >= 0, sdf < 0)
    with pytest.raises(ValueError):
        adaptive_merge(one[:-1], sdf, G)


def test_greedy_merges_best_pair_first_then_rescores():
    # An L: the main cube cut at z = 0 into parts 1 and 2 (a perfect pair), and an arm (0)
    # touching both. The pair (1, 2) goes first; the group {1, 2} then takes the arm.
    main = box_sdf((-0.3, 0, 0), (0.3, 0.3, 0.3))
    sdf = np.minimum(main, box_sdf((0.3, -0.15, 0), (0.3, 0.15, 0.3)))
    labels = np.where(main < 0, 1 + (P[..., 2] > 0), 0)
    labels = np.where(sdf < 0, labels, -1).astype(np.int32)
    _, g0 = no_merge(labels, sdf, G)
    assert g0.edges[1, 2]["score"] > 0.95 > max(g0.edges[0, 1]["score"], g0.edges[0, 2]["score"])
    new, graph = adaptive_merge(labels, sdf, G, threshold=0.95)
    assert graph.number_of_nodes() == 2 and graph.nodes[1]["parts"] == [1, 2]
    assert np.array_equal(new == 1, labels >= 1)
    # the merged pair's edge to the arm is rescored: it is the L's volume score
    assert graph.edges[0, 1]["s_vol"] == pytest.approx(6 / 7, abs=0.02)
    new, graph = adaptive_merge(labels, sdf, G)
    assert graph.number_of_nodes() == 1 and graph.nodes[0]["parts"] == [0, 1, 2]
    assert np.array_equal(new == 0, labels >= 0)
