"""The command line end to end on the packaged sample, and its answers to bad input."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from lightsq.io import load_primitives

# Its tests share module-scoped runs: one worker takes them all (pytest-xdist).
pytestmark = pytest.mark.xdist_group("cli")

REPO = Path(__file__).resolve().parents[1]
LIGHTSQ = Path(sys.executable).with_name("lightsq")
FAST = ["stage.voxelize.resolution=48"]


def _run(args, cwd):
    env = {**os.environ, "OMP_NUM_THREADS": "1", "HYDRA_FULL_ERROR": "0"}
    return subprocess.run([str(LIGHTSQ), *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=600)


@pytest.fixture(scope="module")
def sample_runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cli")
    cache = f"cache.dir={tmp / 'cache'}"
    first = _run([f"hydra.run.dir={tmp / 'a'}", cache, *FAST], tmp)
    second = _run([f"hydra.run.dir={tmp / 'b'}", cache, *FAST], tmp)
    return tmp, first, second


def test_sample_run_writes_a_complete_run_folder(sample_runs):
    tmp, first, _ = sample_runs
    assert first.returncode == 0, first.stderr
    run = tmp / "a"
    for name in ("primitives.json", "primitives.glb", "metrics.json", ".hydra/config.yaml",
                 "preview.png"):
        assert (run / name).is_file(), name
    assert (run / "lightsq.log").is_file()
    abstraction = load_primitives(run / "primitives.json")
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["N"] == len(abstraction.primitives) > 0
    assert metrics["iou"] > 0.6 and metrics["overlap_rate"] < 1.1
    assert set(metrics["seconds"]) == {"canonicalize", "voxelize", "orient", "slice_planes", "convex_split", "merge",
                                       "block", "regrow", "fill", "prune", "refine_joint", "multiscale",
                                       "budget", "export", "reference", "evaluate"}
    assert metrics["provenance"]["input_sha256"] and metrics["provenance"]["seed"] == 0
    assert "IoU" in first.stdout and "fill" in first.stdout


def test_rerun_is_served_from_cache_and_identical(sample_runs):
    tmp, _, second = sample_runs
    assert second.returncode == 0, second.stderr
    metrics = json.loads((tmp / "b" / "metrics.json").read_text())
    assert set(metrics["cache_hits"]) == set(metrics["seconds"])
    for name in ("primitives.json", "primitives.glb"):
        assert (tmp / "a" / name).read_bytes() == (tmp / "b" / name).read_bytes()
    assert "(cached)" in second.stdout


def test_existing_run_folder_is_never_overwritten(sample_runs):
    tmp, _, _ = sample_runs
    before = (tmp / "a" / "primitives.json").read_bytes()
    res = _run([f"hydra.run.dir={tmp / 'a'}", *FAST], tmp)
    assert res.returncode != 0
    assert "already exists" in res.stderr and len(res.stderr.strip().splitlines()) == 1
    assert (tmp / "a" / "primitives.json").read_bytes() == before


def _bad_input(tmp, name):
    """A bad file of each path through the job: absent, a reader's crash, a value check.
    Every other kind is refused by the loader (tests/io/test_mesh_loading.py)."""
    if name == "junk.glb":
        (tmp / name).write_bytes(os.urandom(600))
    elif name == "nan.obj":
        (tmp / name).write_text("v 0 0 0\nv 1 0 nan\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n")
    return tmp / name


@pytest.mark.parametrize("name, word", [("missing.obj", "not found"), ("junk.glb", ""),
                                        ("nan.obj", "NaN")])
def test_bad_input_gives_one_line_and_writes_nothing(tmp_path, name, word):
    out = tmp_path / f"run_{name}"
    res = _run([f"input={_bad_input(tmp_path, name)}", f"hydra.run.dir={out}",
                f"cache.dir={tmp_path / 'cache'}", *FAST], tmp_path)
    lines = res.stderr.strip().splitlines()
    assert res.returncode != 0, name
    assert len(lines) == 1 and name in lines[0], (name, res.stderr)
    assert word.lower() in lines[0].lower(), (name, lines[0])
    assert "Traceback" not in res.stderr + res.stdout
    assert not out.exists(), name
