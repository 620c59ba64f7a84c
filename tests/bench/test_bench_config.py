"""conf/bench.yaml composes into the sweep lightsq-bench runs; the launcher configs instantiate."""

from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate
from omegaconf import OmegaConf

from lightsq import configs
from lightsq.api import load_config
from lightsq.bench import resolvers
from lightsq.bench.callbacks import BenchError, sweep_jobs

CONF = str(Path(__file__).resolve().parents[2] / "conf")


def _compose(overrides):
    with initialize_config_dir(config_dir=CONF, version_base=None):
        return compose("bench", overrides=overrides, return_hydra_config=True)


@pytest.fixture
def data(tmp_path):
    (tmp_path / "small.ply").write_text("x")
    (tmp_path / "big.ply").write_text("x" * 100)
    (tmp_path / "reference").mkdir()
    (tmp_path / "reference" / "result.glb").write_text("x")
    return tmp_path


def test_the_sweep_is_pipelines_by_meshes_largest_first(data):
    cfg = _compose([f"data={data}", "pipelines=[carve,mps]", "exclude=[reference/*]"])
    assert cfg.hydra.mode.name == "MULTIRUN"
    assert cfg.hydra.sweeper.params.pipeline == "carve,mps"
    assert cfg.hydra.sweeper.params.mesh == "'big.ply','small.ply'"
    assert sweep_jobs(cfg) == [("carve", "big.ply"), ("carve", "small.ply"),
                               ("mps", "big.ply"), ("mps", "small.ply")]
    assert cfg.hydra.launcher._target_.endswith("JoblibLauncher")
    assert "stage" in cfg and "cache" in cfg  # the whole lightsq config is there


@pytest.mark.parametrize("pipeline", ["lightsq", "mps"])
def test_every_job_is_scored_on_the_check_grid(data, pipeline):
    # 96 shares no voxel centre with the default 100; a plain run leaves the check out.
    cfg = _compose([f"data={data}", f"pipeline={pipeline}"])
    assert cfg.stage.evaluate.check_resolution == 96
    assert cfg.stage.evaluate.check_sign == cfg.stage.voxelize.sign
    assert load_config(pipeline).stage.evaluate.check_resolution is None


def test_pipelines_are_checked_against_the_configs(data):
    assert resolvers.pipeline_names("all") == configs.pipeline_names()
    assert {"carve", "mps"} <= set(configs.pipeline_names())
    cfg = _compose([f"data={data}", "pipelines=[carve,nope]"])
    with pytest.raises(Exception, match="conf/pipeline/<name>.yaml for nope"):
        OmegaConf.to_container(cfg.hydra.sweeper.params, resolve=True)


def test_extra_sweep_axes_are_refused(data):
    cfg = _compose([f"data={data}"])
    cfg.hydra.overrides.task = ["stage.voxelize.resolution=32,64"]
    with pytest.raises(BenchError, match="sweeps meshes x pipelines x budgets only"):
        sweep_jobs(cfg)


@pytest.mark.parametrize("launcher,target", [("bench_slurm", "SlurmLauncher"),
                                             ("bench_submitit_local", "LocalLauncher"),
                                             ("bench_ray", "RayLauncher")])
def test_launcher_configs_instantiate(data, launcher, target):
    if launcher == "bench_ray":
        pytest.importorskip("hydra_plugins.hydra_ray_launcher.ray_launcher")
    cfg = _compose([f"data={data}", f"hydra/launcher={launcher}"])
    obj = instantiate(cfg.hydra.launcher)
    assert type(obj).__name__ == target
    if launcher == "bench_slurm":
        assert obj.params["cpus_per_task"] == 1 and obj.params["mem_gb"] == 8
        assert obj.params["submitit_folder"].endswith(".submitit/%j")


def test_budgets_sweep_each_pipeline_once_per_budget(data):
    cfg = _compose([f"data={data}", "pipelines=[carve,mps]", "exclude=[reference/*]",
                    "budgets=[8,null,16]"])
    assert cfg.hydra.sweeper.params.max_primitives == "8,null,16"
    jobs = sweep_jobs(cfg)
    assert len(jobs) == 12
    assert jobs[:4] == [("carve@8", "big.ply"), ("carve@8", "small.ply"),
                        ("carve", "big.ply"), ("carve", "small.ply")]
    assert {label for label, _ in jobs} == {"carve", "carve@8", "carve@16", "mps", "mps@8", "mps@16"}
    # Without a list, the one top-level budget: its label says so, its folder differs.
    one = _compose([f"data={data}", "pipelines=[carve]", "max_primitives=16"])
    assert one.hydra.sweeper.params.max_primitives == "16"
    assert {label for label, _ in sweep_jobs(one)} == {"carve@16"}
    none = _compose([f"data={data}", "pipelines=[carve]"])
    assert {label for label, _ in sweep_jobs(none)} == {"carve"}


@pytest.mark.parametrize("bad", ["[0]", "[x]", "[]", "[1.5]"])
def test_a_budget_is_a_positive_integer(data, bad):
    cfg = _compose([f"data={data}", f"budgets={bad}"])
    with pytest.raises(Exception, match="budget"):
        OmegaConf.to_container(cfg.hydra.sweeper.params, resolve=True)


def test_a_budget_list_and_one_budget_are_refused_together(data):
    # Hydra would let the command line's max_primitives replace every swept budget.
    cfg = _compose([f"data={data}", "budgets=[8,16]", "max_primitives=32"])
    with pytest.raises(BenchError, match="both given"):
        sweep_jobs(cfg)
    one = _compose([f"data={data}", "max_primitives=1.5"])
    with pytest.raises(Exception, match="max_primitives: "):
        OmegaConf.to_container(one.hydra.sweeper.params, resolve=True)
