"""prune and multiscale as nodes: what they drop, refine and reuse."""

import numpy as np
import pytest

from lightsq.api import load_config
from lightsq.app import run_job
from lightsq.errors import ConfigError
from lightsq.geometry import superquadric as sq
from lightsq.geometry.fill import FillConfig
from lightsq.geometry.fit import FitConfig
from lightsq.geometry.meshsdf import MeshSDF
from lightsq.geometry.multiscale import Region, fit_partitions, refine_region, stack
from lightsq import shapes

FAST = ["stage.voxelize.resolution=64"]


def _job(path, cache, *extra):
    return run_job(load_config("lightsq", [f"input={path}", f"cache.dir={cache}", *FAST,
                                           *extra]), None)


def test_prune_none_keeps_everything_and_thresholds_discard(shape_file, tmp_path):
    path = shape_file("snowman")
    kept = _job(path, tmp_path, "stage/prune=none")
    pruned = _job(path, tmp_path, "stage.prune.t_offcut=50", "stage.prune.t_connector=50",
                  "stage.prune.t_main=50")
    every = kept.abstraction.primitives
    structural = [p for p in every if p.stage in ("block", "regrow")]
    assert len(every) > len(structural)  # the fill added some
    # Huge thresholds drop every fill primitive but never a block/regrow one.
    assert [p.stage for p in pruned.abstraction.primitives] == [p.stage for p in structural]
    # Only prune and what follows it reran.
    assert set(pruned.metrics["cache_hits"]) >= {"voxelize", "convex_split", "fill", "reference"}
    assert "prune" not in pruned.metrics["cache_hits"]
    assert {p.category for p in every} <= {"main", "connector", "offcut"}


def test_multiscale_targets_reuse_the_cache_and_replace_the_target(shape_file, tmp_path):
    path = shape_file("table")
    base = _job(path, tmp_path)
    refined = _job(path, tmp_path, "stage.multiscale.targets=[0]")
    upstream = {"voxelize", "slice_planes", "convex_split", "merge", "block", "regrow",
                "fill", "prune", "reference"}
    assert set(refined.metrics["cache_hits"]) == upstream
    before, after = base.abstraction.primitives, refined.abstraction.primitives
    assert [p.stage for p in after].count("multiscale") >= 1
    assert len(after) - [p.stage for p in after].count("multiscale") == len(before) - 1
    assert [p.id for p in after] == list(range(len(after)))


def test_unknown_target_is_a_clear_error(shape_file, tmp_path):
    with pytest.raises(ConfigError, match=r"no primitive with id 99"):
        _job(shape_file("table"), tmp_path, "stage.multiscale.targets=[99]")


def test_refining_a_poor_primitive_covers_its_region_better(shape_file):
    # An L-bracket covered by one box: the refinement's partitions follow the L.
    parts = shapes.l_bracket()
    v, f = shapes.union_mesh(parts, resolution=64)
    scale = float(np.max(v.max(0) - v.min(0))) / 2 / 0.96
    center = (v.max(0) + v.min(0)) / 2
    sdf_at = MeshSDF((v - center) / scale, f)
    lo, hi = (v.min(0) - center) / scale, (v.max(0) - center) / scale
    box = (np.array([0.3, 0.3]), (hi - lo) / 2 * 0.9, np.eye(3), (hi + lo) / 2)
    cfg = FillConfig(fit=FitConfig(w=0.1), min_component_voxels=60, min_radius=1.0,
                     min_new_voxels=30, init_reach=np.inf)
    region = Region(box, [], sdf_at, delta=0.04, resolution=48)
    new = fit_partitions(region, cfg, splits=2)
    assert len(new) >= 2
    before, after = region.iou([box]), region.iou(new)
    assert after > before + 0.1
    best, b0, b1 = refine_region(region, cfg, splits=(2, 1))
    assert b0 == before and b1 >= after and region.iou(best) == b1
    # Stacking keeps the target and only adds what covers its leftovers.
    stacked = stack(region, cfg)
    assert stacked[0] is box and region.iou(stacked) >= before
    assert all(np.all(np.isfinite(p[1])) and sq.volume(p[0], p[1]) > 0 for p in new)


def test_a_refinement_that_does_not_help_keeps_the_target():
    # A sphere fitted by the exact sphere: no partition count covers its region better.
    v, f = shapes.union_mesh([shapes.part([1, 1], [0.5, 0.5, 0.5], [0, 0, 0])], resolution=64)
    scale = float(np.max(v.max(0) - v.min(0))) / 2 / 0.96
    sdf_at = MeshSDF((v - (v.max(0) + v.min(0)) / 2) / scale, f)
    ball = (np.array([1.0, 1.0]), np.full(3, 0.96), np.eye(3), np.zeros(3))
    cfg = FillConfig(fit=FitConfig(w=0.1), min_component_voxels=60, min_radius=1.0,
                     min_new_voxels=30, init_reach=np.inf, max_failures=5)
    region = Region(ball, [], sdf_at, delta=0.04, resolution=40)
    best, before, after = refine_region(region, cfg, splits=(2,))
    assert after >= before > 0.95
    assert (len(best) == 1 and best[0] is ball) == (after == before)
