"""Fixtures of the experiments' tests (tests/conftest.py puts experiments/ on the path)."""

from pathlib import Path

import numpy as np
import pytest


@pytest.fixture(scope="session")
def snowman(tmp_path_factory) -> Path:
    """``snowman.ply``: the procedural snowman (:mod:`lightsq.shapes`) as a mesh file."""
    import open3d as o3d

    from lightsq import shapes

    v, f = shapes.union_mesh(shapes.snowman(), resolution=40)
    path = tmp_path_factory.mktemp("meshes") / "snowman.ply"
    mesh = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(v),
                                     o3d.utility.Vector3iVector(np.asarray(f).astype(np.int32)))
    o3d.io.write_triangle_mesh(str(path), mesh)
    return path
