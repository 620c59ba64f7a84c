"""The wheel: built from the checkout, installed into a fresh environment apart from it, run
from an empty folder on a mesh whose path needs quoting, with a config folder of the user's.

The fresh environment reuses the development environment's installed dependencies through
a ``.pth`` line (no network, no reinstall of open3d) but not its editable lightsq, whose
import hook only that environment's own ``.pth`` files load; lightsq, its configs and its
data must come from the wheel.
"""

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from email.parser import Parser
from pathlib import Path

import pytest

# Its tests share module-scoped runs: one worker takes them all (pytest-xdist).
pytestmark = pytest.mark.xdist_group("install")

REPO = Path(__file__).resolve().parents[1]
SOURCES = ("pyproject.toml", "README.md", "LICENSE", "conf", "lightsq")
USER_PIPELINE = """# @package _global_
defaults:
  - carve
  - _self_

pipeline:
  name: mine
"""


def _run(args, **kw):
    res = subprocess.run([str(a) for a in args], capture_output=True, text=True, timeout=300, **kw)
    assert res.returncode == 0, f"{args}\n{res.stdout}\n{res.stderr}"
    return res


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    src.mkdir()
    for name in SOURCES:  # a copy: building in the checkout would leave build/ there
        if (REPO / name).is_dir():
            shutil.copytree(REPO / name, src / name, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy2(REPO / name, src / name)
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
          "-w", tmp / "dist", src])
    (found,) = (tmp / "dist").glob("lightsq-*.whl")
    return found


@pytest.fixture(scope="module")
def installed(wheel, tmp_path_factory) -> Path:
    """A fresh environment with the wheel installed; returns its ``bin/``."""
    venv = tmp_path_factory.mktemp("venv")
    _run([sys.executable, "-m", "venv", "--without-pip", venv])
    python = venv / "bin" / "python"
    purelib = Path(_run([python, "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"])
                   .stdout.strip())
    (purelib / "dev_dependencies.pth").write_text(sysconfig.get_path("purelib") + "\n")
    _run([sys.executable, "-m", "pip", "--python", python, "install", "-q", "--no-deps",
          "--no-index", wheel])
    return venv / "bin"


def test_wheel_holds_every_module_config_and_data_file(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    want = {p.relative_to(REPO).as_posix() for p in (REPO / "lightsq").rglob("*")
            if p.is_file() and "__pycache__" not in p.parts}
    want |= {"lightsq/" + p.relative_to(REPO).as_posix() for p in (REPO / "conf").rglob("*")
             if p.is_file() and "__pycache__" not in p.parts}
    assert want - names == set()
    assert "lightsq/conf/pipeline/carve.yaml" in names and "lightsq/data/sample_figure.ply" in names
    assert not [n for n in names if n.startswith("experiments/")]  # the lab stays in the repo


def test_wheel_metadata_is_ready_for_a_package_index(wheel):
    archive = zipfile.ZipFile(wheel)
    info = next(n.split("/")[0] for n in archive.namelist() if n.endswith(".dist-info/METADATA"))
    meta = Parser().parsestr(archive.read(f"{info}/METADATA").decode())
    assert meta["License-Expression"] == "MIT"
    assert f"{info}/licenses/LICENSE" in archive.namelist()
    assert meta["Description-Content-Type"] == "text/markdown"
    assert "# lightsq" in meta.get_payload()
    assert set(meta.get_all("Provides-Extra")) >= {"viewer", "bench", "ray", "slurm", "physics"}
    assert any(c.startswith("Programming Language :: Python :: 3") for c in meta.get_all("Classifier"))
    entry_points = archive.read(f"{info}/entry_points.txt").decode()
    for script in ("lightsq =", "lightsq-bench =", "lightsq-view ="):
        assert script in entry_points


def test_installed_wheel_runs_a_mesh_from_an_empty_folder(installed, tmp_path):
    # The package must not come from the checkout: run where nothing of it is reachable.
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env.update(OMP_NUM_THREADS="1", HYDRA_FULL_ERROR="0")
    where = _run([installed / "python", "-c", "import lightsq.configs as c; print(c.config_dir())"],
                 cwd=tmp_path, env=env).stdout.strip()
    assert Path(where).is_relative_to(installed.parent) and not Path(where).is_relative_to(REPO)

    mesh = tmp_path / "my meshes" / "stühl (1)'s.ply"
    mesh.parent.mkdir()
    shutil.copy(REPO / "lightsq" / "data" / "sample_figure.ply", mesh)
    user_conf = tmp_path / "my conf"
    (user_conf / "pipeline").mkdir(parents=True)
    (user_conf / "pipeline" / "mine.yaml").write_text(USER_PIPELINE)
    empty = tmp_path / "empty"
    empty.mkdir()
    res = _run([installed / "lightsq", "--config-dir", user_conf, mesh, "pipeline=mine",
                "preview=false", "stage.voxelize.resolution=24", "hydra.run.dir=run"],
               cwd=empty, env=env)
    metrics = json.loads((empty / "run" / "metrics.json").read_text())
    assert metrics["N"] > 0 and metrics["provenance"]["input"] == str(mesh)
    assert metrics["provenance"]["pipeline"] == "mine"
    assert set(metrics["seconds"]) == {"canonicalize", "voxelize", "orient", "fill", "budget",
                                       "export", "reference", "evaluate"}
    assert (empty / "run" / "primitives.json").is_file() and "IoU" in res.stdout
