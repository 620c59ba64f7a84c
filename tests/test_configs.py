"""Every config file composes, and every stage config instantiates."""

from pathlib import Path

import pytest
from hydra.utils import instantiate
from omegaconf import OmegaConf

from lightsq.api import load_config
from lightsq.app import build_pipeline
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
    top = OmegaConf.load(CONF / "config.yaml")  # what ${seed}, ${fit.*} resolve against
    cfg = OmegaConf.merge({"seed": top.seed, "fit": top.fit, "max_primitives": 8},
                          {"node": OmegaConf.load(path)}).node
    stage = instantiate(cfg, _convert_="all")  # as lightsq.app.build_pipeline does
    assert isinstance(stage, Stage)
    # Every key of the file is a parameter of the stage (no silently ignored settings).
    assert set(k for k in cfg if k != "_target_") <= set(stage.params())


def test_stage_implementation_is_swappable_from_overrides():
    cfg = load_config("carve", ["stage/fill=marching_primitives"])
    assert cfg.stage.fill._target_.endswith("MarchingPrimitivesFill")
