import numpy as np
import open3d as o3d
import pytest

from lightsq import shapes


@pytest.fixture(scope="session")
def shape_file(tmp_path_factory):
    """Write a procedural shape from lightsq.shapes as a PLY mesh; returns its path."""
    folder = tmp_path_factory.mktemp("shapes")

    def write(name, resolution=64):
        path = folder / f"{name}_{resolution}.ply"
        if not path.exists():
            v, f = shapes.union_mesh(shapes.SHAPES[name](), resolution=resolution)
            mesh = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(v),
                                             o3d.utility.Vector3iVector(f.astype(np.int32)))
            o3d.io.write_triangle_mesh(str(path), mesh)
        return path

    return write
