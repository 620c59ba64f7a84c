import numpy as np
from scipy.spatial.transform import Rotation

from lightsq.geometry.grid import Grid
from lightsq.geometry import hulls
from lightsq.geometry.hulls import label_by_hulls


def test_voxels_go_to_the_hull_they_are_deepest_in():
    grid = Grid(20)
    pts = grid.centers()
    interior = (np.abs(pts) < 0.8).all(axis=1).reshape(grid.shape)
    left = np.array([[x, y, z] for x in (-0.8, 0.05) for y in (-0.8, 0.8) for z in (-0.8, 0.8)])
    right = left * np.array([-1, 1, 1])  # mirrored: the two hulls overlap in the middle
    labels = label_by_hulls(interior, grid, [left, right])
    flat = labels.reshape(-1)
    assert np.all(flat[~interior.reshape(-1)] == -1)
    assert set(np.unique(flat[interior.reshape(-1)])) == {0, 1}
    inside = interior.reshape(-1)
    assert np.all(flat[inside & (pts[:, 0] < -0.1)] == 0)
    assert np.all(flat[inside & (pts[:, 0] > 0.1)] == 1)


def test_many_facet_hulls_are_labelled_in_bounded_blocks(monkeypatch):
    # A round hull of a few thousand facets (CoACD's have up to ~10^4) against a blocked
    # evaluation that must give the labels of the whole (voxels, facets) table at once.
    grid = Grid(24)
    pts = grid.centers()
    interior = (np.linalg.norm(pts, axis=1) < 0.9).reshape(grid.shape)
    rng = np.random.default_rng(0)
    ball = rng.normal(size=(1500, 3))
    ball = 0.9 * ball / np.linalg.norm(ball, axis=1, keepdims=True)
    halves = [ball[ball[:, 0] <= 0.1], Rotation.from_euler("z", 180, degrees=True).apply(ball[ball[:, 0] <= 0.1])]
    whole = label_by_hulls(interior, grid, halves)
    monkeypatch.setattr(hulls, "_BLOCK", 1000)
    assert np.array_equal(label_by_hulls(interior, grid, halves), whole)
    inside = interior.reshape(-1)
    flat = whole.reshape(-1)
    assert np.all(flat[inside & (pts[:, 0] < -0.2)] == 0) and np.all(flat[inside & (pts[:, 0] > 0.2)] == 1)
