"""Command-line arguments into Hydra overrides: a leading mesh path, quoting, shorthands."""

import sys

import pytest
from hydra import compose, initialize_config_dir

from lightsq import cli
from lightsq.configs import config_dir
from lightsq.overrides import command_line, expand_switches, literal, quote

AWKWARD = ["/data/my chair.glb", "/tmp/ünï cødé/椅子.glb", "it's.glb", "C:\\meshes\\a b.glb",
           "\\\\server\\share\\m.glb", "end\\", "a\\'b", "x${y}.glb", "x\\${y}.glb",
           "a=b,c[d]{e}.glb", "~/meshes/x.glb", "%(s)s #1 \"q\".obj"]


def _input(override: str) -> str:
    with initialize_config_dir(config_dir=str(config_dir()), version_base=None):
        return compose("config", overrides=[override]).input


@pytest.mark.parametrize("path", AWKWARD)
def test_a_quoted_path_reads_back_unchanged_through_hydra(path):
    assert _input("input=" + quote(path)) == path


def test_a_leading_path_becomes_the_input_and_overrides_stay(tmp_path):
    mesh = tmp_path / "a=b.glb"  # exists: a path, though it looks like an override
    mesh.write_bytes(b"")
    assert command_line([str(mesh), "pipeline=carve"]) == ["input=" + quote(str(mesh)), "pipeline=carve"]
    assert command_line(["missing chair.glb"]) == ["input='missing chair.glb'"]
    assert command_line(["pipeline=carve", "x.glb"]) == ["pipeline=carve", "x.glb"]
    assert command_line(["~stage.prune", "seed=1"]) == ["~stage.prune", "seed=1"]
    assert command_line([]) == []


def test_hydra_flags_before_the_path_are_skipped_with_their_values():
    assert command_line(["--config-dir", "mine", "m.glb"]) == ["--config-dir", "mine", "input='m.glb'"]
    assert command_line(["-m", "m.glb", "pipeline=carve,mps"])[:2] == ["-m", "input='m.glb'"]
    assert command_line(["--help"]) == ["--help"]


def test_physics_switch_expands_and_keeps_its_settings():
    assert expand_switches(["physics=true", "physics.density=5", "seed=1"]) == [
        "physics.enabled=true", "physics.density=5", "seed=1"]
    with initialize_config_dir(config_dir=str(config_dir()), version_base=None):
        cfg = compose("config", overrides=command_line(["physics=true", "physics.density=5"]))
    assert cfg.physics.enabled is True and cfg.physics.density == 5


def test_literals():
    from pathlib import Path

    assert [literal(v) for v in (None, True, [1, 2.5], Path("a b"), 3)] == [
        "null", "true", "[1,2.5]", "'a b'", "3"]


def test_help_lists_pipelines_options_and_examples(monkeypatch, capsys):
    monkeypatch.setattr(sys, "argv", ["lightsq", "--help"])
    with pytest.raises(SystemExit) as stop:
        cli.main()
    assert stop.value.code in (0, None)
    text = capsys.readouterr().out
    assert "Usage: lightsq [MESH]" in text and "Examples:" in text
    assert "pipeline: carve, lightsq, mps, one_per_hull" in text
    for option in ("physics=true", "quiet=true", "stage.voxelize.resolution", "--config-dir"):
        assert option in text
    assert "n_iter" not in text  # not the raw config dump
