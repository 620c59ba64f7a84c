"""Run folders as the viewer reads them, and how a refine composes its config."""

from __future__ import annotations

import pytest
from omegaconf import OmegaConf

from lightsq.primitives import Primitive
from lightsq.viewer.runs import RefineError, RunFolder, refine_config, target_id


def _prims(stages):
    return [Primitive.make(i, (1, 1), (0.1, 0.1, 0.1), [[1, 0, 0], [0, 1, 0], [0, 0, 1]], (0, 0, 0), s)
            for i, s in enumerate(stages)]


def test_ids_of_a_refined_run_trace_back_to_the_ids_before_refinement():
    # Before: ids 0..5; targets 1 and 4 became two and three pieces.
    run = _prims(["fill", "multiscale", "multiscale", "fill", "fill", "multiscale", "multiscale",
                  "multiscale", "fill"])
    assert [target_id(run, [1, 4], i) for i in (0, 3, 4, 8)] == [0, 2, 3, 5]
    for piece in (1, 2, 5, 6, 7):
        with pytest.raises(RefineError) as err:
            target_id(run, [1, 4], piece)
        assert err.value.status == 400
    # Without targets, ids are unchanged (a 'multiscale' stage name alone does not matter).
    assert [target_id(_prims(["block", "fill", "fill"]), [], i) for i in range(3)] == [0, 1, 2]


def test_refine_config_adds_the_target_and_anchors_relative_paths(small_run, tmp_path):
    import shutil

    run_dir = tmp_path / "r"
    shutil.copytree(small_run, run_dir)
    cfg = OmegaConf.load(run_dir / ".hydra" / "config.yaml")
    cfg.pipeline.nodes.append({"name": "multiscale"})
    cfg.stage.multiscale = {"targets": []}
    cfg.input, cfg.cache.dir = "meshes/a.ply", "outputs/cache"
    OmegaConf.save(cfg, run_dir / ".hydra" / "config.yaml")
    (run_dir / ".hydra" / "hydra.yaml").write_text("hydra:\n  runtime:\n    cwd: /somewhere/else\n")
    new = refine_config(RunFolder.open(run_dir), 2)
    assert list(new.stage.multiscale.targets) == [2]
    assert new.input == "/somewhere/else/meshes/a.ply" and new.cache.dir == "/somewhere/else/outputs/cache"
    assert OmegaConf.load(run_dir / ".hydra" / "config.yaml").input == "meshes/a.ply"  # untouched
    cfg.stage.multiscale.targets = "auto"
    OmegaConf.save(cfg, run_dir / ".hydra" / "config.yaml")
    with pytest.raises(RefineError) as err:
        refine_config(RunFolder.open(run_dir), 2)
    assert err.value.status == 409 and "auto" in str(err.value)


def test_a_folder_without_primitives_json_is_not_a_run(tmp_path):
    with pytest.raises(Exception, match="no primitives.json"):
        RunFolder.open(tmp_path)
