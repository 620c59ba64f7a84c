"""export: the files a run folder receives (primitives.json, primitives.glb, parts.glb,
primitives.usda)."""

from __future__ import annotations

from dataclasses import dataclass

from ..io import dumps_primitives, primitives_glb
from ..io.parts import gltf_parts_glb, parts_glb
from ..io.usd import primitives_usda
from ..pipeline import Stage
from ..primitives import Abstraction
from . import keys


@dataclass(frozen=True)
class Export(Stage):
    """Serialize the primitives; the runner's caller writes ``files`` into the run folder,
    so a cached export still gives every run folder all its files.

    ``parts.glb`` is the input split by owning primitive: for a glTF input it is split
    from the file itself, keeping materials, UVs and textures; otherwise it holds the
    loaded (repaired) geometry.
    """

    inputs = (keys.PRIMITIVES, keys.FRAME, keys.MESH, keys.SOURCE)
    outputs = (keys.FILES,)
    version = 4  # 4: primitives.usda written as text

    n_lat: int = 24
    n_lon: int = 48

    def __call__(self, primitives, frame, mesh, source):
        abstraction = Abstraction(frame=frame, primitives=tuple(primitives))
        if source.path.lower().endswith((".glb", ".gltf")):
            parts = gltf_parts_glb(source.path, abstraction)
        else:
            parts = parts_glb(mesh.vertices, mesh.faces, abstraction)
        return {keys.FILES.name: {
            "primitives.json": dumps_primitives(abstraction).encode("utf-8"),
            "primitives.glb": primitives_glb(abstraction, n_lat=self.n_lat, n_lon=self.n_lon),
            "parts.glb": parts,
            "primitives.usda": primitives_usda(abstraction, n_lat=self.n_lat, n_lon=self.n_lon),
        }}
