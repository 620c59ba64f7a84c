"""Regenerate the sample mesh shipped in lightsq/data (a procedural capsule figure)."""

from pathlib import Path

import numpy as np
import open3d as o3d

from lightsq import shapes

out = Path(__file__).resolve().parents[1] / "lightsq" / "data" / "sample_figure.ply"
v, f = shapes.union_mesh(shapes.figure(), resolution=96)
mesh = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(v),
                                 o3d.utility.Vector3iVector(f.astype(np.int32)))
mesh = mesh.simplify_quadric_decimation(8000)
assert mesh.is_watertight()
o3d.io.write_triangle_mesh(str(out), mesh, write_ascii=False, compressed=False,
                           write_vertex_normals=False, write_vertex_colors=False)
print(out, len(mesh.triangles), "faces")
