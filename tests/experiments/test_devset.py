"""experiments.devset: the lightsq-bench command line, and a missing data folder."""

import pytest

from experiments import devset
from experiments.devset import bench_args


def test_devset_wrapper_builds_a_lightsq_bench_command(tmp_path):
    args = bench_args([tmp_path / "a.glb", tmp_path / "it's.ply"], ["carve", "mps"], tmp_path / "o",
                      None, 1, ["stage.voxelize.resolution=64"])
    assert args[0] == f"data=['{tmp_path / 'a.glb'}','{tmp_path}/it\\'s.ply']"
    assert args[1:] == ["pipelines=[carve,mps]", f"out={tmp_path / 'o'}", "hydra.launcher.n_jobs=1",
                        "cache.enabled=false", "stage.voxelize.resolution=64"]


def test_a_missing_default_data_folder_skips_and_a_missing_given_one_is_an_error(
        tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(devset, "DATA", tmp_path / "absent")
    assert devset.main([]) == 0
    assert "skipped" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_:
        devset.main(["--data", str(tmp_path / "absent")])
    assert exit_.value.code == 2
