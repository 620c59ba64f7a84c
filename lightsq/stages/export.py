"""export: the files a run folder receives (primitives.json, primitives.glb)."""

from __future__ import annotations

from dataclasses import dataclass

from ..io import dumps_primitives, primitives_glb
from ..pipeline import Stage
from ..primitives import Abstraction
from . import keys


@dataclass(frozen=True)
class Export(Stage):
    """Serialize the primitives; the runner's caller writes ``files`` into the run folder,
    so a cached export still gives every run folder all its files."""

    inputs = (keys.PRIMITIVES, keys.FRAME)
    outputs = (keys.FILES,)
    version = 1

    n_lat: int = 24
    n_lon: int = 48

    def __call__(self, primitives, frame):
        abstraction = Abstraction(frame=frame, primitives=tuple(primitives))
        return {"files": {
            "primitives.json": dumps_primitives(abstraction).encode("utf-8"),
            "primitives.glb": primitives_glb(abstraction, n_lat=self.n_lat, n_lon=self.n_lon),
        }}
