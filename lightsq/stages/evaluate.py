"""evaluate: N, voxel IoU, overlap rate, CD and EMD (§4; protocol in lightsq.metrics)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..metrics import evaluate
from ..pipeline import Stage
from . import keys


@dataclass(frozen=True)
class Evaluate(Stage):
    """Metrics of the primitives against the input mesh; interior voxels come from the SDF."""

    inputs = (keys.MESH, keys.SDF, keys.GRID, keys.FRAME, keys.PRIMITIVES)
    outputs = (keys.METRICS,)
    version = 1

    seed: int = 0

    def __call__(self, mesh, sdf, grid, frame, primitives):
        return {"metrics": evaluate(mesh, np.asarray(sdf) < 0, tuple(primitives), frame, grid,
                                    seed=self.seed)}
