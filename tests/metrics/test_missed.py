"""Where the missed volume goes: causes, local thickness, and the fill's recorded reasons."""

import numpy as np

from lightsq import shapes
from lightsq.geometry.fill import REASONS, FillConfig, carving_fill
from lightsq.geometry.grid import Grid
from lightsq.metrics.missed import THICKNESS_BINS, missed_volume, thickness_bins
from lightsq.metrics.volume import coverage_counts
from lightsq.primitives import Primitive

GRID = Grid(32)
V = GRID.voxel


def _sdf(parts):
    return shapes.union_sdf(GRID.centers(), parts)[0].reshape(GRID.shape).astype(np.float32)


def _prims(params):
    return [Primitive.make(i, *p) for i, p in enumerate(params)]


def _sums_to_total(report):
    assert np.isclose(sum(report["by_cause"].values()), report["total"])
    assert np.isclose(sum(report["by_thickness"].values()), report["total"])


def test_thickness_bins_of_slabs():
    z = GRID.centers()[:, 2].reshape(GRID.shape)
    for half, expected in ((0.7 * V, "under_2V"), (1.5 * V, "2V_to_4V"), (6 * V, "over_4V")):
        sdf = np.abs(z) - half  # an infinite slab 2 * half thick
        bins = thickness_bins(sdf, V)[sdf < 0]
        assert THICKNESS_BINS[int(bins.max())] == expected


def test_a_small_thin_plate_is_left_by_the_size_rule_and_counted_thin():
    box = shapes.part([0.2, 0.2], [0.5, 0.5, 0.5], [-0.3, 0, 0])
    plate = shapes.part([0.2, 0.2], [0.1, 0.1, 0.7 * V], [0.6, 0, 0])  # far from the box
    sdf = _sdf([box, plate])
    res = carving_fill(sdf, GRID, FillConfig(max_primitives=1))
    plate_voxels = (_sdf([plate]) < 0)
    assert 0 < np.count_nonzero(plate_voxels) < FillConfig().min_component_voxels
    assert np.all(res.unfilled[plate_voxels] == REASONS.index("size"))
    counts = coverage_counts(_prims(res.primitives), GRID)
    report = missed_volume(sdf < 0, counts, sdf, V, unfilled=res.unfilled, reasons=REASONS,
                           clearance=2.0)
    _sums_to_total(report)
    share = np.count_nonzero(plate_voxels) / np.count_nonzero(sdf < 0)
    assert np.isclose(report["by_cause"]["size"], share)
    assert report["by_thickness"]["under_2V"] >= share


def test_a_limit_and_a_pruned_primitive_are_named():
    a = shapes.part([1, 1], [0.3, 0.3, 0.3], [-0.5, 0, 0])
    b = shapes.part([1, 1], [0.3, 0.3, 0.3], [0.5, 0, 0])
    sdf = _sdf([a, b])
    interior = sdf < 0
    final = coverage_counts(_prims([a]), GRID)
    before_prune = coverage_counts(_prims([a, b]), GRID) > 0
    report = missed_volume(interior, final, sdf, V, causes=[("pruned", before_prune)])
    _sums_to_total(report)
    b_share = np.count_nonzero(interior & (_sdf([b]) < 0)) / np.count_nonzero(interior)
    assert np.isclose(report["by_cause"]["pruned"], b_share)
    assert report["by_cause"]["not_covered"] < 0.05 * b_share
    # A fill stopped after one primitive leaves the other sphere to its limit.
    res = carving_fill(sdf, GRID, FillConfig(max_primitives=1))
    assert np.count_nonzero(res.unfilled == REASONS.index("max_primitives")) > 0.5 * b_share * np.count_nonzero(interior)
