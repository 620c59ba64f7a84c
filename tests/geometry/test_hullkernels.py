"""The lattice-hull kernels against direct formulations."""

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from lightsq.geometry import hullkernels
from lightsq.geometry.convexity import _hull_mask


def _blob(seed, shape=(9, 11, 7)):
    rng = np.random.default_rng(seed)
    mask = rng.random(shape) < 0.35
    mask[4, 5, 3] = True
    return mask


@pytest.mark.parametrize("seed", range(6))
def test_line_extremes_are_the_first_and_last_voxels_of_every_axis_line(seed):
    mask = _blob(seed)
    want = np.zeros_like(mask)
    idx = np.argwhere(mask)
    for x, y, z in idx:
        ends = []
        for line, i in ((mask[:, y, z], x), (mask[x, :, z], y), (mask[x, y, :], z)):
            on = np.flatnonzero(line)
            ends.append(i in (on[0], on[-1]))
        want[x, y, z] = all(ends)
    np.testing.assert_array_equal(hullkernels.line_extremes(mask), np.argwhere(want))


@pytest.mark.parametrize("seed", range(4))
def test_hull_mask_holds_exactly_the_lattice_points_of_the_hull(seed):
    mask = _blob(seed)
    hull = ConvexHull(np.argwhere(mask).astype(float))
    grid = np.argwhere(np.ones_like(mask)).astype(float)
    inside = np.all(grid @ hull.equations[:, :3].T + hull.equations[:, 3] <= 1e-6, axis=1)
    np.testing.assert_array_equal(_hull_mask(mask), inside.reshape(mask.shape))
