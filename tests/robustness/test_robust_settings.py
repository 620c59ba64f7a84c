"""Settings are checked before any work: one line naming the key, nothing written."""

import pytest

from robust_cli import CHEAP, assert_one_error_line, lightsq, refused_in_process
from lightsq.api import load_config
from lightsq.errors import ConfigError
from lightsq.settings import MAX_RESOLUTION, check


def test_bad_resolution_is_refused_before_anything_is_written(tmp_path, box):
    res = lightsq([f"input={box}", f"hydra.run.dir={tmp_path / 'R'}", *CHEAP,
                   "stage.voxelize.resolution=abc"], tmp_path)
    assert res.returncode == 1
    assert_one_error_line(res.stderr, res.stdout, "stage.voxelize.resolution")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("value", ["-5", "0", "4", "3", "2000", "1.5", "true"])
def test_every_bad_resolution_is_refused(tmp_path, box, value, monkeypatch, capsys):
    code, out, err = refused_in_process([f"input={box}", f"hydra.run.dir={tmp_path / 'R'}",
                                         *CHEAP, f"stage.voxelize.resolution={value}"],
                                        tmp_path, monkeypatch, capsys)
    assert code == 1
    assert_one_error_line(err, out, "stage.voxelize.resolution")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("override, words", [
    ("fit.w=-1", ["fit.w", "stage.block.fit.w", "at least 0"]),
    ("fit.n_iter=abc", ["fit.n_iter", "integer"]),
    ("prune.t_main=-1", ["prune.t_main", "stage.fill.prune.t_main", "at least 0"]),
    ("stage.fill.min_precision=nan", ["stage.fill.min_precision", "finite"]),
    ("stage.block.settle_ties=3", ["stage.block.settle_ties", "true or false"]),
    ("seed=-1", ["seed", "at least 0"]),
    (f"stage.voxelize.resolution={MAX_RESOLUTION + 1}", ["between 8 and 256", "memory"]),
    ("stage.evaluate.check_resolution=4", ["stage.evaluate.check_resolution", "between 8 and 256"]),
    ("stage.evaluate.check_resolution=96.5", ["stage.evaluate.check_resolution", "integer"]),
])
def test_every_numeric_setting_is_typed_and_ranged(override, words):
    with pytest.raises(ConfigError) as err:
        check(load_config("lightsq", [override]))
    for word in words:
        assert word in str(err.value)


@pytest.mark.parametrize("pipeline", ["lightsq", "carve", "mps", "one_per_hull"])
def test_shipped_configs_pass(pipeline):
    check(load_config(pipeline, ["stage.voxelize.resolution=8"]))
    check(load_config(pipeline, [f"stage.voxelize.resolution={MAX_RESOLUTION}"]))


def test_unknown_key_is_one_line(tmp_path, box):
    res = lightsq([f"input={box}", "stage.voxelize.resolutoin=32"], tmp_path)
    assert res.returncode == 1
    assert_one_error_line(res.stderr, res.stdout, "stage.voxelize.resolutoin")
    assert list(tmp_path.iterdir()) == []
