"""multiscale: refine chosen primitives at a finer resolution (§3.5, Eq. 8)."""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass, field

import numpy as np
from threadpoolctl import threadpool_limits

from ..errors import ConfigError
from ..geometry.fit import FitConfig
from ..geometry.multiscale import (MEASURES, Refinement, refine_primitives, region_fill_config,
                                   split_options, worst_fits)
from ..pipeline import Stage
from ..primitives import Primitive
from . import keys

log = logging.getLogger("lightsq.stages")


@dataclass(frozen=True)
class GridSplit(Stage):
    """Replace each target primitive by the carving fill of its region, split evenly.

    ``targets``: a list of primitive ids (those of the run's ``primitives.json`` before
    refinement), ``"auto"`` for the ``k`` primitives with the worst local fit
    (``auto_measure``: ``"mean"`` surface error or ``"total"`` misfit volume, see
    :func:`~lightsq.geometry.multiscale.worst_fits`), or empty for no refinement.
    The other fields are :func:`~lightsq.geometry.multiscale.refine_primitives`' settings
    (sizes in main-grid voxels); ``fit`` is the shared fit with its prior ``w`` replaced.
    Either way a target's result is tagged ``stage: multiscale``.
    """

    inputs = (keys.PRUNED_PRIMITIVES, keys.MESH, keys.FRAME, keys.SDF, keys.GRID)
    outputs = (keys.PRIMITIVES,)
    # 8: the fit settings as one FitConfig parameter (the same results); 9: the compiled
    # fitting loop, its damping floored
    version = 9

    fit: FitConfig = field(default_factory=FitConfig)
    w: float = 0.1  # Eq. (5) prior for the finer fits, replacing fit.w (conf/stage/multiscale)
    targets: object = field(default_factory=list)
    k: int = 3
    auto_measure: str = "mean"
    delta: float = 0.04
    voxel_factor: float = 2.0
    max_resolution: int = 128
    splits: object = (2, 1, "refit", "stack")
    split_min_ratio: float = 0.5
    sign: str = "auto"
    sign_rays: int = 3
    min_component_voxels: int = 8
    min_radius: float = 0.5
    min_new_voxels: int = 4
    max_failures: int = 10

    def __call__(self, pruned_primitives, mesh, frame, sdf, grid):
        prims = tuple(pruned_primitives)
        refined = self.refinements(prims, mesh, frame, sdf, grid)
        return {keys.PRIMITIVES.name: replace_targets(prims, refined)}

    def refinements(self, prims, mesh, frame, sdf, grid) -> dict[int, Refinement]:
        """Each target's :class:`~lightsq.geometry.multiscale.Refinement`, by id."""
        chosen = self.chosen(prims, np.asarray(sdf), grid)
        if not chosen:
            return {}
        options = self.split_options()  # checked before the mesh SDF is built
        cfg = region_fill_config(dataclasses.replace(self.fit, w=self.w), self.voxel_factor,
                                 self.min_radius, self.min_component_voxels,
                                 self.min_new_voxels, self.max_failures)
        at = [i for i, p in enumerate(prims) if p.id in chosen]
        with threadpool_limits(1):
            found = refine_primitives([p.params() for p in prims], at,
                                      frame.to_normalized(mesh.vertices), mesh.faces, grid, cfg,
                                      options, delta=self.delta, voxel_factor=self.voxel_factor,
                                      max_resolution=self.max_resolution,
                                      min_ratio=self.split_min_ratio, sign=self.sign,
                                      sign_rays=self.sign_rays)
        out = {prims[i].id: r for i, r in found.items()}
        for pid, r in out.items():
            log.info("multiscale: primitive %d: local IoU %.3f -> %.3f (%s)", pid, r.before,
                     r.after, "kept" if r.choice is None
                     else f"{r.choice}: {len(r.primitives)} primitives")
        return out

    def chosen(self, prims, sdf, grid) -> list[int]:
        """The target ids: ``targets`` checked, or the ``k`` worst fits for ``"auto"``."""
        if self.targets in ("auto", ["auto"]):
            if self.auto_measure not in MEASURES:
                raise ConfigError(f"stage.multiscale.auto_measure: {self.auto_measure!r} is "
                                  f"not one of {', '.join(MEASURES)}")
            return worst_fits([p.params() for p in prims], sdf, grid, self.k, self.auto_measure)
        ids = [int(t) for t in (self.targets or [])]
        bad = [t for t in ids if not 0 <= t < len(prims)]
        if bad:
            raise ConfigError(f"stage.multiscale.targets: no primitive with id {bad[0]} "
                              f"(this run has ids 0..{len(prims) - 1})")
        return sorted(set(ids))

    def split_options(self) -> tuple:
        try:
            return split_options(self.splits)
        except ValueError as err:
            raise ConfigError(f"stage.multiscale.splits: {err}") from None


def replace_targets(prims, refined: dict) -> tuple:
    """``prims`` with each refined target (by id) replaced by its refinement's primitives,
    renumbered ``0..N-1``. A target nothing beat comes back as itself (``[target]``),
    tagged like every target's result so ids stay in step (``viewer.runs.target_id``)."""
    out = []
    for p in prims:
        if p.id not in refined:
            out.append(dataclasses.replace(p, id=len(out)))
            continue
        for params in refined[p.id].primitives:
            out.append(Primitive.make(len(out), *params, stage="multiscale", category=p.category))
    return tuple(out)
