"""Fixtures of the benchmark tests: procedural meshes on disk and the lightsq-bench command."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

LIGHTSQ_BENCH = Path(sys.executable).with_name("lightsq-bench")
#: Small grids keep every job to a few seconds (the check grid's 30 shares no centre with 32).
FAST = ["stage.voxelize.resolution=32", "stage.evaluate.check_resolution=30"]


def write_ply(path: Path, vertices: np.ndarray, faces: np.ndarray) -> Path:
    import open3d as o3d

    mesh = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(vertices),
                                     o3d.utility.Vector3iVector(faces.astype(np.int32)))
    o3d.io.write_triangle_mesh(str(path), mesh)
    return path


@pytest.fixture(scope="session")
def procedural_meshes(tmp_path_factory) -> Path:
    """A folder with two procedural meshes: ``snowman.ply`` and ``dumbbell.ply``."""
    from lightsq import shapes

    folder = tmp_path_factory.mktemp("meshes")
    for name in ("snowman", "dumbbell"):
        write_ply(folder / f"{name}.ply", *shapes.union_mesh(getattr(shapes, name)(), resolution=40))
    return folder


@pytest.fixture(scope="session")
def bench_cache(tmp_path_factory) -> Path:
    """One stage cache for the session's sweeps (later sweeps of the same jobs are quick)."""
    return tmp_path_factory.mktemp("bench_cache")


def _run_bench(args, cwd, timeout=300):
    env = {**os.environ, "OMP_NUM_THREADS": "1", "HYDRA_FULL_ERROR": "0"}
    return subprocess.run([str(LIGHTSQ_BENCH), *map(str, args), *FAST], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="session")
def run_bench():
    """``run_bench(args, cwd)`` runs ``lightsq-bench ARGS`` (on 32^3 grids) in ``cwd``."""
    return _run_bench
