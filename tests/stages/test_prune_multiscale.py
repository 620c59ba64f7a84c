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
from lightsq.geometry.grid import Grid
from lightsq.geometry.multiscale import (Region, fit_partitions, refine_region, refit, stack,
                                         worst_fits)
from lightsq.stages.multiscale import GridSplit
from lightsq import shapes

FAST = ["stage.voxelize.resolution=64"]


def _job(path, cache, *extra):
    return run_job(load_config("lightsq", [f"input={path}", f"cache.dir={cache}", *FAST,
                                           *extra]), None)


# Pruning after the fill (the default prunes inside its loop, where the thresholds are the
# fill's too): a threshold change reruns prune onwards only. One block per merged part:
# split into its pieces, the snowman's merged part needs no fill primitive, and these
# tests need some to prune.
POST_HOC = ("stage.fill.prune_in_loop=false", "stage.block.split_below=0")


def test_prune_none_keeps_everything_and_thresholds_discard(shape_file, tmp_path):
    path = shape_file("snowman")
    kept = _job(path, tmp_path, "stage/prune=none", *POST_HOC)
    pruned = _job(path, tmp_path, "prune.t_offcut=50", "prune.t_connector=50",
                  "prune.t_main=50", *POST_HOC)
    every = kept.abstraction.primitives
    structural = [p for p in every if p.stage in ("block", "regrow")]
    assert len(every) > len(structural)  # the fill added some
    # Huge thresholds drop every fill primitive but never a block/regrow one.
    assert [p.stage for p in pruned.abstraction.primitives] == [p.stage for p in structural]
    # Only prune and what follows it reran.
    assert set(pruned.metrics["cache_hits"]) >= {"voxelize", "convex_split", "fill", "reference"}
    assert "prune" not in pruned.metrics["cache_hits"]
    assert {p.category for p in every} <= {"main", "connector", "offcut"}


def test_a_threshold_that_keeps_the_same_primitives_reruns_prune_alone(shape_file, tmp_path):
    path = shape_file("snowman")
    base = _job(path, tmp_path, *POST_HOC)
    nudged = _job(path, tmp_path, "prune.t_offcut=2.500001", *POST_HOC)
    ran = set(nudged.metrics["seconds"]) - set(nudged.metrics["cache_hits"])
    assert ran == {"prune"}                        # multiscale, export, evaluate: cached
    assert nudged.metrics["N"] == base.metrics["N"] and nudged.metrics["iou"] == base.metrics["iou"]
    moved = _job(path, tmp_path, "prune.t_offcut=50", "prune.t_connector=50",
                 "prune.t_main=50", *POST_HOC)
    assert {"prune", "refine_joint", "multiscale", "export", "evaluate"} <= (
        set(moved.metrics["seconds"]) - set(moved.metrics["cache_hits"]))
    assert moved.metrics["N"] < base.metrics["N"]


@pytest.fixture(scope="module")
def table_cache(tmp_path_factory):
    """One stage cache for the table's runs: each test below varies multiscale alone."""
    return tmp_path_factory.mktemp("table_cache")


#: The tests sharing ``table_cache`` run on one worker (pytest-xdist).
table_runs = pytest.mark.xdist_group("table_runs")


@table_runs
def test_multiscale_targets_reuse_the_cache_and_replace_the_target(shape_file, table_cache):
    path = shape_file("table")
    base = _job(path, table_cache)
    refined = _job(path, table_cache, "stage.multiscale.targets=[0]")
    upstream = {"canonicalize", "voxelize", "orient", "slice_planes", "convex_split", "merge", "block", "regrow",
                "fill", "prune", "refine_joint", "reference"}
    assert set(refined.metrics["cache_hits"]) == upstream
    before, after = base.abstraction.primitives, refined.abstraction.primitives
    assert [p.stage for p in after].count("multiscale") >= 1
    assert len(after) - [p.stage for p in after].count("multiscale") == len(before) - 1
    assert [p.id for p in after] == list(range(len(after)))


@table_runs
def test_unknown_target_is_a_clear_error(shape_file, table_cache):
    with pytest.raises(ConfigError, match=r"no primitive with id 99"):
        _job(shape_file("table"), table_cache, "stage.multiscale.targets=[99]")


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
    best, b0, b1, choice = refine_region(region, cfg, options=(2, 1))
    assert b0 == before and b1 >= after and region.iou(best) == b1 and choice in (2, 1)
    # Stacking keeps the target and only adds what covers its leftovers.
    stacked = stack(region, cfg)
    assert stacked[0] is box and region.iou(stacked) >= before
    assert all(np.all(np.isfinite(p[1])) and sq.volume(p[0], p[1]) > 0 for p in new)


def _sphere_sdf():
    """The mesh SDF of a sphere normalized to radius 0.96."""
    v, f = shapes.union_mesh([shapes.part([1, 1], [0.5, 0.5, 0.5], [0, 0, 0])], resolution=64)
    scale = float(np.max(v.max(0) - v.min(0))) / 2 / 0.96
    return MeshSDF((v - (v.max(0) + v.min(0)) / 2) / scale, f)


_SPHERE_FILL = FillConfig(fit=FitConfig(w=0.1), min_component_voxels=60, min_radius=1.0,
                          min_new_voxels=30, init_reach=np.inf, max_failures=5)


def test_a_refinement_that_does_not_help_keeps_the_target():
    # A sphere fitted by the exact sphere: no partition count covers its region better.
    ball = (np.array([1.0, 1.0]), np.full(3, 0.96), np.eye(3), np.zeros(3))
    cfg = _SPHERE_FILL
    region = Region(ball, [], _sphere_sdf(), delta=0.04, resolution=40)
    best, before, after, choice = refine_region(region, cfg, options=(2,))
    assert after >= before > 0.95
    assert (len(best) == 1 and best[0] is ball) == (after == before) == (choice is None)


def test_refit_moves_an_undersized_target_onto_the_finer_surface():
    small = (np.array([1.0, 1.0]), np.full(3, 0.8), np.eye(3), np.zeros(3))
    cfg = _SPHERE_FILL
    region = Region(small, [], _sphere_sdf(), delta=0.2, resolution=40)
    new = refit(region, cfg)
    assert np.all(new[0][1] > 0.9) and region.iou(new) > region.iou([small]) + 0.2
    r = refine_region(region, cfg, options=("refit",))
    assert r.after == region.iou(new) and r.after > r.before and r.choice == "refit"


@pytest.mark.parametrize("bad", [0, -1, "split", 1.5])
def test_unknown_refinement_options_are_a_clear_error(bad):
    with pytest.raises(ConfigError, match=r"stage.multiscale.splits: .* neither"):
        GridSplit(splits=[2, bad]).split_options()
    assert GridSplit(splits=[2, "refit"]).split_options() == (2, "refit")


def test_auto_targets_rank_by_mean_surface_error_or_total_misfit():
    g = Grid(48)
    P = g.centers()
    big = (np.array([1.0, 1.0]), np.full(3, 0.5), np.eye(3), np.array([-0.3, 0.0, 0.0]))
    small = (np.array([1.0, 1.0]), np.full(3, 0.12), np.eye(3), np.array([0.6, 0.0, 0.0]))
    # The shape: the big sphere 2 % larger than its primitive (a thin misfit shell, large
    # in volume) and a small box the small sphere fits badly (a thick misfit, per area).
    sdf = np.minimum(np.linalg.norm(P - big[3], axis=1) - 0.51,
                     np.max(np.abs(P - small[3]) - 0.13, axis=1)).reshape(g.shape)
    assert worst_fits([big, small], sdf, g, k=1, measure="total") == [0]
    assert worst_fits([big, small], sdf, g, k=1, measure="mean") == [1]
    assert worst_fits([big, small], sdf, g, k=5) == [0, 1]
    with pytest.raises(ConfigError, match="auto_measure"):
        GridSplit(targets="auto", auto_measure="max").chosen((), sdf, g)


@table_runs
def test_multiscale_benchmark_refines_each_target_once_and_scores_as_the_pipeline(
        shape_file, table_cache):
    from experiments.multiscale import measure
    path = shape_file("table")
    overrides = [f"cache.dir={table_cache}", *FAST]
    r = measure(str(path), k=2, overrides=overrides)
    assert [t["id"] for t in r["targets"]] == sorted(t["id"] for t in r["targets"])
    assert len(r["targets"]) == 2
    assert all(t["after"] >= t["before"] for t in r["targets"])
    assert all((t["choice"] is None) == (t["after"] == t["before"]) for t in r["targets"])
    # The same refinement through the pipeline gives the same primitives and metrics.
    job = _job(path, table_cache, "stage.multiscale.targets=auto", "stage.multiscale.k=2")
    assert job.metrics["N"] == r["after"]["N"]
    assert job.metrics["iou"] == pytest.approx(r["after"]["iou"])
    assert job.metrics["cd"] == pytest.approx(r["after"]["cd"])
