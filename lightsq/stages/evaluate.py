"""evaluate: N, voxel IoU, overlap rate, CD and EMD (§4; protocol in lightsq.metrics).

Two nodes: ``reference`` samples the input's visible surface once (it depends on the mesh
alone, so a rerun after a change downstream of voxelize finds it cached), ``evaluate``
scores the primitives against it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..metrics import reference_samples, score
from ..metrics.surface import transport_solver
from ..pipeline import Stage
from . import keys


@dataclass(frozen=True)
class Reference(Stage):
    """The input's visible surface samples in the evaluation frame (``seed`` seeds the
    whole evaluation: :func:`~lightsq.metrics.score` reads it from the reference)."""

    inputs = (keys.MESH,)
    outputs = (keys.REFERENCE,)
    version = 2

    seed: int = 0

    def __call__(self, mesh):
        return {"reference": reference_samples(mesh, seed=self.seed)}


@dataclass(frozen=True)
class Evaluate(Stage):
    """Metrics of the primitives against the input; interior voxels come from the SDF."""

    inputs = (keys.REFERENCE, keys.SDF, keys.GRID, keys.FRAME, keys.PRIMITIVES)
    outputs = (keys.METRICS,)
    version = 3  # 3: the reference's seed seeds the primitives' side too

    def __post_init__(self):
        transport_solver()  # its import happens now, as the pipeline is built

    def __call__(self, reference, sdf, grid, frame, primitives):
        return {"metrics": score(reference, np.asarray(sdf) < 0, tuple(primitives), frame, grid)}
