"""Fixtures of the robustness suite: the box mesh as a file and a warm cache."""

from pathlib import Path

import pytest

from robust_cli import CHEAP, lightsq, write_obj


@pytest.fixture(scope="session")
def box(tmp_path_factory) -> Path:
    return write_obj(tmp_path_factory.mktemp("mesh") / "box.obj")


@pytest.fixture(scope="session")
def warm(tmp_path_factory, box):
    """``(cwd, args)`` of a cheap run on the box whose every stage is already cached."""
    cwd = tmp_path_factory.mktemp("warm")
    args = [f"input={box}", f"cache.dir={cwd / 'cache'}", *CHEAP]
    res = lightsq([*args, f"hydra.run.dir={cwd / 'first'}"], cwd)
    assert res.returncode == 0, res.stderr
    return cwd, args
