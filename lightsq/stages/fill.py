"""fill: cover the shape with superquadrics (carving fill or the Marching-Primitives baseline)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from threadpoolctl import threadpool_limits

from ..geometry.fill import FillConfig, carving_fill
from ..geometry.fit import FitConfig
from ..geometry.history import FillHistory
from ..geometry.mps import marching_primitives
from ..geometry.prune import PruneConfig
from ..pipeline import Stage
from ..primitives import Primitive
from . import keys


@dataclass(frozen=True)
class CarvingFill(Stage):
    """Light-SQ's fill: relaxed weights (Eq. 5) and SDF carving (Eq. 6) after every fit.

    Lengths are in voxels. ``fit`` holds Eq. (5)'s prior ``w`` and decay constant ``C``
    and the fit truncation, annealed from ``tau_start`` to ``tau_end`` (see
    :mod:`lightsq.geometry.fit`).
    """

    inputs = (keys.SDF, keys.GRID)
    outputs = (keys.PRIMITIVES, keys.CARVED_SDF, keys.OWNER, keys.FILL_HISTORY)
    # 7: the fit and pruning settings as config parameters (the same results); 8: the
    # compiled fitting loop, its damping floored
    version = 8

    fit: FitConfig = field(default_factory=FitConfig)
    max_primitives: int = 200
    min_component_voxels: int = 30
    min_radius: float = 1.0
    min_new_voxels: int = 20
    min_new_share: float = 0.0
    min_precision: float = 0.7
    #: The paper's exact pruning: skip a component inside the loop when its inscribed
    #: sphere is below its category's threshold (``prune``; the prune node's defaults
    #: when not given). Off: the prune node filters afterwards, and ``prune`` is dropped
    #: (``None``), so the thresholds are no part of the fill's cache key.
    prune_in_loop: bool = False
    prune: PruneConfig | None = None

    def __post_init__(self):
        kept = (self.prune or PruneConfig()) if self.prune_in_loop else None
        object.__setattr__(self, "prune", kept)

    def config(self) -> FillConfig:
        return FillConfig(fit=self.fit, max_primitives=self.max_primitives,
                          min_component_voxels=self.min_component_voxels,
                          min_radius=self.min_radius, min_new_voxels=self.min_new_voxels,
                          min_new_share=self.min_new_share,
                          min_precision=self.min_precision, prune=self.prune)

    def _fill(self, sdf, grid, prior=(), owner=None):
        # Small repeated LM solves run ~10x slower with two BLAS threads than with one.
        with threadpool_limits(1):
            result = carving_fill(np.asarray(sdf), grid, self.config(), owner=owner,
                                  start_index=len(prior))
        cats = {a.primitive: a.category for a in result.attempts if a.accepted and a.category}
        prims = tuple(prior) + tuple(
            Primitive.make(len(prior) + i, *p, stage="fill",
                           category=cats.get(len(prior) + i, "main"))
            for i, p in enumerate(result.primitives))
        history = FillHistory.from_attempts(result.attempts, result.unfilled)
        return {keys.PRIMITIVES.name: prims, keys.CARVED_SDF.name: result.carved,
                keys.OWNER.name: result.owner, keys.FILL_HISTORY.name: history}

    def __call__(self, sdf, grid):
        return self._fill(sdf, grid)


@dataclass(frozen=True)
class ResumeFill(CarvingFill):
    """The carving fill started from earlier primitives (§3.3.2 step 3, after regrow).

    ``sdf`` is bound to the SDF the earlier stages carved and ``prior_owner`` to their
    update history; the output holds the earlier primitives first, then the fill's.
    """

    inputs = (keys.SDF, keys.GRID, keys.PRIOR_PRIMITIVES, keys.PRIOR_OWNER)
    # 4: the fit and pruning settings as config parameters (the same results); 5: the
    # compiled fitting loop, its damping floored
    version = 5

    def __call__(self, sdf, grid, prior_primitives, prior_owner):
        return self._fill(sdf, grid, tuple(prior_primitives), np.asarray(prior_owner))


@dataclass(frozen=True)
class MarchingPrimitivesFill(Stage):
    """The Marching-Primitives baseline (Liu et al. 2023): no carving, its own weights."""

    inputs = (keys.SDF, keys.GRID)
    outputs = (keys.PRIMITIVES,)
    version = 1

    truncation_voxels: float = 1.2
    max_primitives: int = 200
    seed: int = 0

    def __call__(self, sdf, grid):
        with threadpool_limits(1):
            found = marching_primitives(np.asarray(sdf), grid,
                                        truncation_voxels=self.truncation_voxels,
                                        max_primitives=self.max_primitives, seed=self.seed)
        return {keys.PRIMITIVES.name: tuple(Primitive.make(i, *p, stage="fill")
                                            for i, p in enumerate(found))}
