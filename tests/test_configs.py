"""Every config file composes, and every stage config instantiates."""

from pathlib import Path

import pytest
from hydra.utils import instantiate

from lightsq.api import load_config
from lightsq.app import build_pipeline
from lightsq.geometry.fit import FitConfig
from lightsq.geometry.prune import PruneConfig
from lightsq.pipeline import Stage

CONF = Path(__file__).resolve().parents[1] / "conf"
PIPELINES = sorted(p.stem for p in (CONF / "pipeline").glob("*.yaml"))
STAGE_FILES = sorted((CONF / "stage").glob("*/*.yaml"))


@pytest.mark.parametrize("pipeline", PIPELINES)
def test_pipeline_composes_and_builds(pipeline):
    cfg = load_config(pipeline)
    assert cfg.pipeline.name == pipeline
    pipe = build_pipeline(cfg)
    assert [n.name for n in pipe.topological_order()][:3] == ["canonicalize", "voxelize", "orient"]
    # voxelize samples the turned mesh; everything downstream reads the oriented frame
    assert pipe.node("voxelize").inputs["mesh"] == "canonical_mesh"
    assert pipe.producer("frame").name == "orient"


@pytest.mark.parametrize("path", STAGE_FILES, ids=lambda p: f"{p.parent.name}/{p.stem}")
def test_every_stage_config_instantiates(path):
    # Composed as a run composes it (the lightsq pipeline has every node), so ${fit},
    # ${prune}, ${seed} resolve and a file's own defaults list (carving_resume) applies.
    node, impl = path.parent.name, path.stem
    cfg = load_config("lightsq", [f"stage/{node}={impl}", "max_primitives=8"]).stage[node]
    stage = instantiate(cfg, _convert_="all")  # as lightsq.app.build_pipeline does
    assert isinstance(stage, Stage)
    # Every key of the file is a parameter of the stage (no silently ignored settings).
    assert set(k for k in cfg if k != "_target_") <= set(stage.params())


def test_fit_and_prune_settings_are_one_node_each_shared_by_the_stages():
    cfg = load_config("lightsq", ["fit.w=0.05", "prune.t_main=2.0",
                                  "stage.fill.prune_in_loop=true"])
    pipe = build_pipeline(cfg)
    for name in ("block", "regrow", "fill", "budget"):
        assert pipe.node(name).stage.fit == FitConfig(w=0.05)
    assert pipe.node("multiscale").stage.fit.w == 0.05  # its own w replaces it in the fits
    assert pipe.node("prune").stage.thresholds == PruneConfig(t_main=2.0)
    assert pipe.node("fill").stage.prune == PruneConfig(t_main=2.0)
    # Off, the fill's cache key does not see the thresholds: a change reruns prune alone.
    off = [build_pipeline(load_config("lightsq", [f"prune.t_main={t}",
                                                  "stage.fill.prune_in_loop=false"])).node("fill").stage
           for t in (1.0, 2.0)]
    assert off[0].params() == off[1].params() and off[0].prune is None


def test_stage_implementation_is_swappable_from_overrides():
    cfg = load_config("carve", ["stage/fill=marching_primitives"])
    assert cfg.stage.fill._target_.endswith("MarchingPrimitivesFill")


def test_no_pruning_turns_the_fills_in_loop_pruning_off_too():
    # The "w/o pruning" row: neither the prune node nor the fill's loop drops a candidate.
    default = build_pipeline(load_config("lightsq"))
    assert default.node("fill").stage.prune_in_loop and default.node("prune").stage.discard
    none = build_pipeline(load_config("lightsq", ["stage/prune=none"]))
    assert not none.node("fill").stage.prune_in_loop and not none.node("prune").stage.discard
    assert none.node("fill").stage.prune is None
