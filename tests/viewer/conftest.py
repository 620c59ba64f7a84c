"""Run folders and servers for the viewer tests.

``small_run`` is a real run (carve pipeline, 32³ grid) of a procedural snowman, with the
Hydra config a run folder carries. ``multiscale_run`` is a copy whose config declares a
multiscale node, refined by :func:`split_run_job`, a stand-in for the multiscale stage
(which this repository may not have yet) that splits the targeted primitive in two.
"""

from __future__ import annotations

import functools
import os
import shutil
import threading
from pathlib import Path

import numpy as np
import open3d as o3d
import pytest
from omegaconf import OmegaConf

from lightsq import shapes
from lightsq.api import load_config
from lightsq.app import run_job
from lightsq.io import load_mesh, load_primitives
from lightsq.primitives import Primitive
from lightsq.stages.export import Export
from lightsq.io.mesh import SourceFile
from lightsq.viewer import runs
from lightsq.viewer.server import make_server

REPO = Path(__file__).resolve().parents[2]
#: Where the browser tests leave their screenshots (CI keeps the folder as an artefact).
ARTIFACTS = Path(os.environ.get("LIGHTSQ_TEST_ARTIFACTS", REPO / "outputs" / "test-artifacts")) / "viewer"


def write_run(tmp: Path, pipeline: str = "carve", overrides=()) -> Path:
    """A real run folder of the snowman, as the ``lightsq`` command would leave it."""
    mesh_path = tmp / "snowman.ply"
    if not mesh_path.exists():
        v, f = shapes.union_mesh(shapes.snowman(), resolution=40)
        o3d.io.write_triangle_mesh(str(mesh_path), o3d.geometry.TriangleMesh(
            o3d.utility.Vector3dVector(v), o3d.utility.Vector3iVector(f)))
    cfg = load_config(pipeline, [f"input={mesh_path}", "stage.voxelize.resolution=32",
                                 f"cache.dir={tmp / 'cache'}", *overrides])
    run_dir = tmp / f"run_{pipeline}"
    run_job(cfg, run_dir)
    (run_dir / ".hydra").mkdir()
    OmegaConf.save(cfg, run_dir / ".hydra" / "config.yaml")
    return run_dir


@pytest.fixture(scope="session")
def small_run(tmp_path_factory) -> Path:
    return write_run(tmp_path_factory.mktemp("viewer"))


@pytest.fixture()
def make_run():
    """``make_run(tmp, pipeline, overrides)``: a further real run folder."""
    return write_run


@pytest.fixture(scope="session")
def artifacts() -> Path:
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    return ARTIFACTS


def split_run_job(cfg, run_dir: Path, given=None) -> None:
    """Stand-in for ``run_job`` with multiscale: each target primitive becomes two halves.

    Like the real stage, targets are ids of the unrefined primitives (``cfg.source_run``,
    or those ``given`` as multiscale's input) and the output is renumbered from 0 with
    each target's pieces in its place. Primitives ``given`` as the final ones (an edit)
    are exported as they are.
    """
    ab = load_primitives(Path(str(cfg.source_run)) / "primitives.json")
    given = given or {}
    targets = set() if "primitives" in given else set(cfg.stage.multiscale.targets)
    out = []
    for p in given.get("primitives", given.get("pruned_primitives", ab.primitives)):
        if p.id not in targets:
            out.append(Primitive.make(len(out), p.shape, p.scale, p.R, p.t, p.stage, p.category))
            continue
        axis = int(np.argmax(p.scale))
        half = np.array(p.scale)
        half[axis] /= 2
        for sign in (-1.0, 1.0):
            t = p.t + sign * half[axis] * p.R[:, axis]
            out.append(Primitive.make(len(out), p.shape, half, p.R, t, "multiscale", p.category))
    mesh, _ = load_mesh(cfg.input)
    files = Export()(primitives=tuple(out), frame=ab.frame, mesh=mesh, source=SourceFile())["files"]
    run_dir.mkdir(parents=True, exist_ok=True)
    for name, data in files.items():
        (run_dir / name).write_bytes(data)
    (run_dir / "metrics.json").write_text('{"N": %d}\n' % len(out))


@pytest.fixture()
def multiscale_run(small_run, tmp_path) -> Path:
    """A copy of ``small_run`` whose pipeline declares a multiscale node."""
    run_dir = tmp_path / "ms_run"
    shutil.copytree(small_run, run_dir)
    cfg = OmegaConf.load(run_dir / ".hydra" / "config.yaml")
    cfg.pipeline.nodes.append({"name": "multiscale"})
    cfg.stage.multiscale = {"targets": []}
    cfg.source_run = str(small_run)
    OmegaConf.save(cfg, run_dir / ".hydra" / "config.yaml")
    return run_dir


class Served:
    """A viewer server running in a thread of the test process."""

    def __init__(self, run_dir: Path, refine=None, edit=None):
        self.server, self.viewer = make_server(run_dir, refine=refine, edit=edit)
        self.port = self.server.server_address[1]
        self.url = f"http://127.0.0.1:{self.port}/"
        self.thread = threading.Thread(target=self.server.serve_forever, daemon=True)
        self.thread.start()

    def close(self):
        self.server.shutdown()
        self.server.server_close()
        self.thread.join(5)


@pytest.fixture()
def serve():
    """``serve(run_dir, refine=None, edit=None)`` starts a server; all are stopped after the test."""
    started = []

    def start(run_dir, refine=None, edit=None):
        s = Served(run_dir, refine, edit)
        started.append(s)
        return s

    yield start
    for s in started:
        s.close()


@pytest.fixture()
def split_job():
    """The stand-in multiscale job itself, for tests that wrap it."""
    return split_run_job


@pytest.fixture()
def fake_refine():
    """The real refine with the stand-in job: folder naming, config and clean-up are real."""
    return functools.partial(runs.refine, run_job=split_run_job)
