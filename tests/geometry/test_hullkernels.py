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


def _beyond(mask, v, d):
    """Whether a part voxel lies on the ray from ``v`` along ``d`` (``v`` excluded)."""
    p = v + d
    while np.all(p >= 0) and np.all(p < mask.shape):
        if mask[tuple(p)]:
            return True
        p = p + d
    return False


@pytest.mark.parametrize("seed", range(6))
def test_line_extremes_are_the_ends_of_every_lattice_line_through_them(seed):
    mask = _blob(seed)
    assert len(hullkernels.DIRECTIONS) == 13
    want = np.zeros_like(mask)
    for v in np.argwhere(mask):
        want[tuple(v)] = all(not (_beyond(mask, v, d) and _beyond(mask, v, -d))
                             for d in hullkernels.DIRECTIONS)
    got = hullkernels.line_extremes(mask)
    np.testing.assert_array_equal(got, np.argwhere(want))
    # Every hull vertex is a candidate.
    pts = np.argwhere(mask)
    vertices = {tuple(pts[i]) for i in ConvexHull(pts.astype(float)).vertices}
    assert vertices <= {tuple(v) for v in got}
    assert len(got) < len(pts)


@pytest.mark.parametrize("seed", range(4))
def test_hull_mask_holds_exactly_the_lattice_points_of_the_hull(seed):
    mask = _blob(seed)
    hull = ConvexHull(np.argwhere(mask).astype(float))
    grid = np.argwhere(np.ones_like(mask)).astype(float)
    inside = np.all(grid @ hull.equations[:, :3].T + hull.equations[:, 3] <= 1e-6, axis=1)
    np.testing.assert_array_equal(_hull_mask(mask), inside.reshape(mask.shape))



@pytest.mark.parametrize("seed", range(12))
def test_the_lattice_of_a_hull_from_its_facet_shadows_equals_the_plane_by_plane_count(seed):
    rng = np.random.default_rng(seed)
    shape = tuple(int(v) for v in rng.integers(3, 14, 3))
    if seed % 3 == 0:      # a flat slab with sloped and vertical sides
        mask = np.zeros(shape, bool)
        mask[1:-1, :, : max(2, shape[2] // 2)] = True
        mask[0, : shape[1] // 2] = True
    else:
        mask = rng.random(shape) < (0.1 if seed % 3 == 1 else 0.4)
    pts = np.argwhere(mask).astype(float)
    hull = ConvexHull(pts)
    eq = np.ascontiguousarray(np.round(hull.equations, 9))
    want = hullkernels.lattice_in_planes(eq, *shape, 1e-9, 1e-6)
    got = hullkernels.lattice_in_hull(pts, np.ascontiguousarray(hull.simplices, np.int64), eq,
                                      *shape, 1e-9, 1e-6)
    np.testing.assert_array_equal(got, want)
    assert want.sum() >= mask.sum()
