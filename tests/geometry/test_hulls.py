import numpy as np

from lightsq.geometry.grid import Grid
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
