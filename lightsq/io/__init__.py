"""Input and output: meshes in, ``primitives.json`` and GLB out."""

from lightsq.io.gltf import primitives_glb
from lightsq.io.mesh import Mesh, load_mesh, mesh_file_hash
from lightsq.io.primitives_json import dumps_primitives, load_primitives, loads_primitives

__all__ = [
    "Mesh",
    "dumps_primitives",
    "load_mesh",
    "load_primitives",
    "loads_primitives",
    "mesh_file_hash",
    "primitives_glb",
]
