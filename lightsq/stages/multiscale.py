"""multiscale: refine chosen primitives at a finer resolution (§3.5, Eq. 8)."""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass, field

import numpy as np
from threadpoolctl import threadpool_limits

from ..errors import ConfigError
from ..geometry.meshsdf import MeshSDF
from ..geometry.multiscale import MEASURES, NAMED, Region, refine_region, worst_fits
from ..pipeline import Stage
from ..primitives import Primitive
from . import keys
from .fitparams import FitParams
from ..geometry.fill import FillConfig

log = logging.getLogger("lightsq.stages")


@dataclass(frozen=True)
class GridSplit(FitParams, Stage):
    """Replace each target primitive by the carving fill of its region, split evenly.

    ``targets``: a list of primitive ids (those of the run's ``primitives.json`` before
    refinement), ``"auto"`` for the ``k`` primitives with the worst local fit
    (``auto_measure``: ``"mean"`` surface error or ``"total"`` misfit volume, see
    :func:`~lightsq.geometry.multiscale.worst_fits`), or empty for no refinement.
    ``delta`` dilates the region (normalized units); the region is sampled at
    ``resolution^3`` from the mesh; each candidate of ``splits`` (partition counts per
    axis, ``"refit"``, ``"stack"``) is fitted, and the best by IoU inside the region
    replaces the target, which stays when no candidate beats it
    (:func:`~lightsq.geometry.multiscale.refine_region`).
    Either way a target's result is tagged ``stage: multiscale``.
    """

    inputs = (keys.PRUNED_PRIMITIVES, keys.MESH, keys.FRAME, keys.SDF, keys.GRID)
    outputs = (keys.PRIMITIVES,)
    version = 7  # 7: winding-number sign of the region's samples

    w: float = 0.1  # Eq. (5) prior for the finer fits (see conf/stage/multiscale)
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

    def chosen(self, prims, sdf, grid) -> list[int]:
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

    def resolution_for(self, prim, grid) -> int:
        """Cells per axis of the region's grid for voxels ``voxel_factor`` times finer."""
        L = float(np.max(prim.a)) + self.delta
        return int(np.clip(np.ceil(2 * L * self.voxel_factor / grid.voxel), 16,
                           self.max_resolution))

    def __call__(self, pruned_primitives, mesh, frame, sdf, grid):
        out, _ = self.refine(tuple(pruned_primitives), mesh, frame, sdf, grid)
        return {"primitives": out}

    def refine(self, prims, mesh, frame, sdf, grid):
        """The primitives with every target refined, and one report row per target:
        ``{"id", "before", "after", "choice", "n"}`` (local IoUs, the winning option or
        ``None`` when the target stays, and how many primitives replace it)."""
        chosen = self.chosen(prims, np.asarray(sdf), grid)
        if not chosen:
            return prims, []
        options = self.split_options()  # checked before the mesh SDF is built
        sdf_at = MeshSDF(frame.to_normalized(mesh.vertices), mesh.faces, self.sign,
                         self.sign_rays)
        cfg = self.fill_config()
        out, report = [], []
        with threadpool_limits(1):
            for p in prims:
                if p.id not in chosen:
                    out.append(dataclasses.replace(p, id=len(out)))
                    continue
                region = self.region(p, prims, sdf_at, grid)
                r = refine_region(region, cfg, options, self.split_min_ratio)
                log.info("multiscale: primitive %d: local IoU %.3f -> %.3f (%s)", p.id, r.before,
                         r.after, "kept" if r.choice is None
                         else f"{r.choice}: {len(r.primitives)} primitives")
                report.append({"id": p.id, "before": r.before, "after": r.after,
                               "choice": r.choice, "n": len(r.primitives)})
                # A target nothing beats comes back as itself (``[target]``), tagged like
                # every target's result so ids stay in step (``viewer.runs.target_id``).
                for params in r.primitives:
                    out.append(Primitive.make(len(out), *params, stage="multiscale",
                                              category=p.category))
        return tuple(out), report

    def split_options(self) -> tuple:
        """``splits`` checked: partition counts (>= 1) and the names of ``NAMED``."""
        opts = self.splits if isinstance(self.splits, (list, tuple)) else (self.splits,)
        out = []
        for o in opts:
            if o in NAMED:
                out.append(o)
            elif isinstance(o, int) and not isinstance(o, bool) and o >= 1:
                out.append(int(o))
            else:
                raise ConfigError(f"stage.multiscale.splits: {o!r} is neither a partition "
                                  f"count (>= 1) nor one of {', '.join(NAMED)}")
        return tuple(out)

    def fill_config(self) -> FillConfig:
        """The region's fill: the stage's sizes (main-grid voxels) on the finer grid."""
        f = self.voxel_factor
        return FillConfig(fit=self.fit_config(), min_radius=self.min_radius * f,
                          min_component_voxels=int(self.min_component_voxels * f ** 3),
                          min_new_voxels=int(self.min_new_voxels * f ** 3), init_reach=np.inf,
                          max_failures=self.max_failures)

    def region(self, prim, prims, sdf_at, grid) -> Region:
        others = [q.params() for q in prims if q.id != prim.id]
        return Region(prim.params(), others, sdf_at, self.delta, self.resolution_for(prim, grid))
