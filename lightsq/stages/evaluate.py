"""evaluate: N, voxel IoU, overlap rate, CD and EMD (§4; protocol in lightsq.metrics), and
where the missed volume goes (:mod:`lightsq.metrics.missed`).

Two nodes: ``reference`` samples the input's visible surface once (it depends on the mesh
alone, so a rerun after a change downstream of voxelize finds it cached), ``evaluate``
scores the primitives against it. :class:`Evaluate` attributes missed volume to the
budget only; :class:`FillEvaluate` also reads the fill's history and the primitives before
pruning, for pipelines with a carving fill.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.fill import REASONS
from ..metrics import reference_samples, score
from ..metrics.missed import missed_volume
from ..metrics.surface import transport_solver
from ..metrics.volume import check_grid_scores, coverage_counts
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
        return {keys.REFERENCE.name: reference_samples(mesh, seed=self.seed)}


@dataclass(frozen=True)
class Evaluate(Stage):
    """Metrics of the primitives against the input; interior voxels come from the SDF.

    ``metrics["missed"]`` splits the interior the primitives miss into ``budget`` (covered
    before the budget node) and ``not_covered``, and by local thickness.

    With ``check_resolution`` set, ``metrics["check"]`` holds the IoU and overlap rate on
    a grid of that resolution, the interior there from the fit grid's distances and,
    near the surface, from the mesh's inside test ``check_sign``
    (:func:`~lightsq.metrics.volume.check_grid_scores`): a fit that only suits the fit
    grid's voxel centres scores lower there.
    """

    inputs = (keys.MESH, keys.REFERENCE, keys.SDF, keys.GRID, keys.FRAME, keys.PRIMITIVES,
              keys.UNBUDGETED_PRIMITIVES)
    outputs = (keys.METRICS,)
    version = 5  # 4: the missed-volume breakdown; 5: the check grid

    check_resolution: int | None = None
    check_sign: str = "auto"

    def __post_init__(self):
        transport_solver()  # its import happens now, as the pipeline is built

    def _score(self, mesh, reference, sdf, grid, frame, primitives, unbudgeted, causes=(),
               **fill):
        """The metrics, with ``causes`` after ``budget`` and ``fill`` (the fill's reasons
        and clearance) handed to :func:`~lightsq.metrics.missed.missed_volume`."""
        sdf = np.asarray(sdf)
        interior = sdf < 0
        out = score(reference, interior, tuple(primitives), frame, grid)
        budget = ("budget", coverage_counts(unbudgeted, grid) > 0)
        out["missed"] = missed_volume(interior, coverage_counts(primitives, grid), sdf,
                                      grid.voxel, causes=[budget, *causes], **fill)
        if self.check_resolution is not None:
            out["check"] = check_grid_scores(sdf, grid, frame.to_normalized(mesh.vertices),
                                             mesh.faces, primitives, self.check_resolution,
                                             self.check_sign)
        return out

    def __call__(self, mesh, reference, sdf, grid, frame, primitives, unbudgeted_primitives):
        return {keys.METRICS.name: self._score(mesh, reference, sdf, grid, frame, primitives,
                                       unbudgeted_primitives)}


@dataclass(frozen=True)
class FillEvaluate(Evaluate):
    """:class:`Evaluate` that also names the fill's causes: ``pruned`` (covered by a
    primitive before pruning: bind ``filled_primitives`` to the fill's output),
    ``clearance`` (within ``clearance`` voxels of a final primitive) and the fill's
    rejection reasons from its history."""

    inputs = Evaluate.inputs + (keys.FILLED_PRIMITIVES, keys.FILL_HISTORY)
    version = 2  # 2: the check grid

    clearance: float = 2.0

    def __call__(self, mesh, reference, sdf, grid, frame, primitives, unbudgeted_primitives,
                 filled_primitives, fill_history):
        pruned = ("pruned", coverage_counts(filled_primitives, grid) > 0)
        return {keys.METRICS.name: self._score(mesh, reference, sdf, grid, frame, primitives,
                                       unbudgeted_primitives, causes=[pruned],
                                       unfilled=np.asarray(fill_history.unfilled),
                                       reasons=REASONS, clearance=self.clearance)}
