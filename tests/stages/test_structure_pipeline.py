"""The structure-aware pipeline on procedural shapes with known parts."""

import pytest

from lightsq import shapes
from lightsq.api import load_config
from lightsq.app import run_job
from lightsq.geometry.grid import Grid
from lightsq.metrics.structure import structure_scores

FAST = ["stage.voxelize.resolution=64"]


def _job(path, pipeline, cache, *extra):
    cfg = load_config(pipeline, [f"input={path}", f"cache.dir={cache}", *FAST, *extra])
    return run_job(cfg, None)


# The snowman at the benchmark's (and the paper's) 100^3; at 64^3 the adaptive merge joins
# its middle, head and hat into one part again (S > tau_m there; 0.56-0.69 at 100^3).
@pytest.mark.parametrize("name, resolution", [("table", 64), ("mug", 64), ("snowman", 100)])
def test_lightsq_primitives_align_with_known_parts(name, resolution, shape_file, tmp_path):
    # at 100^3 the mesh as the structure benchmark writes it (marching cubes at 96)
    path = shape_file(name, resolution=96 if resolution == 100 else 64)
    results = {}
    for pipeline in ("lightsq", "carve"):
        job = _job(path, pipeline, tmp_path / "cache", f"stage.voxelize.resolution={resolution}")
        results[pipeline] = structure_scores(job.abstraction.primitives, shapes.SHAPES[name](),
                                             job.abstraction.frame, Grid(resolution))
        assert job.metrics["iou"] > 0.85
    mine = results["lightsq"]
    assert mine["pure_share"] >= 0.9
    assert mine["parts_covered"] == 1.0
    assert mine["pure_share"] >= results["carve"]["pure_share"]


def test_a_merged_part_one_block_cannot_follow_is_fitted_as_its_pieces(shape_file, tmp_path):
    # At 64^3 the merge joins the snowman's spheres into one part; its one block is a
    # spindle through the stack, and the fill tiles the rest with slivers.
    path = shape_file("snowman")
    whole = _job(path, "lightsq", tmp_path / "cache", "stage.block.split_below=0")
    split = _job(path, "lightsq", tmp_path / "cache")
    assert {p.stage for p in split.abstraction.primitives} <= {"block", "regrow"}
    assert split.metrics["N"] <= 4 < whole.metrics["N"]
    assert split.metrics["iou"] > whole.metrics["iou"] + 0.02


def test_moving_structural_primitives_a_voxel_raises_the_iou_and_keeps_the_parts(shape_file,
                                                                                   tmp_path):
    path = shape_file("snowman", resolution=96)
    fixed, moved = (_job(path, "lightsq", tmp_path / "cache", "stage.voxelize.resolution=100",
                         f"stage.refine_joint.structural_max_move={m}") for m in (0, 1))
    assert moved.metrics["iou"] > fixed.metrics["iou"]
    # The hat's box grows a voxel into the head where the two overlap already; no
    # primitive ends under the 90 % line.
    scores = structure_scores(moved.abstraction.primitives, shapes.SHAPES["snowman"](),
                              moved.abstraction.frame, Grid(100))
    assert min(scores["purity"]) >= 0.9 and scores["parts_covered"] == 1.0


def test_block_and_regrow_primitives_come_first_and_are_main(shape_file, tmp_path):
    job = _job(shape_file("table"), "lightsq", tmp_path / "cache")
    stages = [p.stage for p in job.abstraction.primitives]
    structural = [s for s in stages if s in ("block", "regrow")]
    assert structural and stages[:len(structural)] == structural
    assert all(p.category == "main" for p in job.abstraction.primitives
               if p.stage in ("block", "regrow"))
    # One-per-hull stops after block: as many primitives as merged parts, all "block".
    oph = _job(shape_file("table"), "one_per_hull", tmp_path / "cache")
    assert {p.stage for p in oph.abstraction.primitives} == {"block"}
    assert len(oph.abstraction.primitives) == len(structural)


def test_fill_or_merge_change_does_not_rerun_voxelize_or_slices(shape_file, tmp_path):
    path = shape_file("l_bracket")
    first = _job(path, "lightsq", tmp_path / "cache")
    assert first.metrics["cache_hits"] == []
    # what follows the changed stage reruns only if that stage's output changed
    fill = _job(path, "lightsq", tmp_path / "cache", "stage.fill.min_new_voxels=25")
    assert set(fill.metrics["cache_hits"]) >= {"voxelize", "slice_planes", "convex_split",
                                               "merge", "block", "regrow", "reference"}
    assert "fill" not in fill.metrics["cache_hits"]
    merge = _job(path, "lightsq", tmp_path / "cache", "stage.merge.threshold=0.75")
    assert set(merge.metrics["cache_hits"]) >= {"voxelize", "slice_planes", "convex_split",
                                                "reference"}
    assert "merge" not in merge.metrics["cache_hits"]
    again = _job(path, "lightsq", tmp_path / "cache")
    assert set(again.metrics["cache_hits"]) == set(again.metrics["seconds"])


@pytest.mark.parametrize("swap", ["stage/slice_planes=uniform", "stage/convex_split=none",
                                  "stage/merge=none", "stage/prune=none"])
def test_every_structure_variant_runs_on_a_small_shape(swap, shape_file, tmp_path):
    job = _job(shape_file("snowman"), "lightsq", tmp_path / "cache", swap)
    assert len(job.abstraction.primitives) > 0 and job.metrics["iou"] > 0.8


def test_coacd_split_swaps_in(shape_file, tmp_path):
    pytest.importorskip("coacd")
    job = _job(shape_file("l_bracket", 48), "one_per_hull", tmp_path / "cache",
               "stage/convex_split=coacd", "stage.convex_split.resolution=500")
    assert 2 <= len(job.abstraction.primitives) <= 8 and job.metrics["iou"] > 0.8
