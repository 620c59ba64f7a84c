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
from lightsq.geometry.multiscale import local_iou, refine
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
    new = refine(box, [], sdf_at, cfg, delta=0.04, resolution=48, splits=2)
    assert len(new) >= 2
    before = local_iou([box], box, [], sdf_at, 0.04, 48)
    after = local_iou(new, box, [], sdf_at, 0.04, 48)
    assert after > before + 0.1
    assert all(np.all(np.isfinite(p[1])) and sq.volume(p[0], p[1]) > 0 for p in new)
