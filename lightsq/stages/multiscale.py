"""multiscale: refine chosen primitives at a finer resolution (§3.5, Eq. 8)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np
from threadpoolctl import threadpool_limits

from ..errors import ConfigError
from ..geometry.meshsdf import MeshSDF
from ..geometry.multiscale import local_errors, refine
from ..pipeline import Stage
from ..primitives import Primitive
from . import keys
from .fitparams import FitParams
from ..geometry.fill import FillConfig


@dataclass(frozen=True)
class GridSplit(FitParams, Stage):
    """Replace each target primitive by the carving fill of its region, split evenly.

    ``targets``: a list of primitive ids (those of the run's ``primitives.json`` before
    refinement), ``"auto"`` for the ``k`` primitives with the largest local misfit, or
    empty for no refinement. ``delta`` dilates the region (normalized units); the region
    is sampled at ``resolution^3`` from the mesh and split ``splits`` times per axis.
    """

    inputs = (keys.PRUNED_PRIMITIVES, keys.MESH, keys.FRAME, keys.SDF, keys.GRID)
    outputs = (keys.PRIMITIVES,)
    version = 3

    w: float = 0.1  # Eq. (5) prior for the finer fits (see conf/stage/multiscale)
    targets: object = field(default_factory=list)
    k: int = 3
    delta: float = 0.04
    voxel_factor: float = 2.0
    max_resolution: int = 128
    splits: int = 2
    split_min_ratio: float = 0.5
    sign_rays: int = 3
    min_component_voxels: int = 8
    min_radius: float = 0.5
    min_new_voxels: int = 4

    def chosen(self, prims, sdf, grid) -> list[int]:
        if self.targets in ("auto", ["auto"]):
            err = local_errors([p.params() for p in prims], sdf, grid)
            return sorted(int(i) for i in np.argsort(-err, kind="stable")[: self.k])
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
        prims = tuple(pruned_primitives)
        chosen = self.chosen(prims, np.asarray(sdf), grid)
        if not chosen:
            return {"primitives": prims}
        sdf_at = MeshSDF(frame.to_normalized(mesh.vertices), mesh.faces, self.sign_rays)
        f = self.voxel_factor
        cfg = FillConfig(fit=self.fit_config(), min_radius=self.min_radius * f,
                         min_component_voxels=int(self.min_component_voxels * f ** 3),
                         min_new_voxels=int(self.min_new_voxels * f ** 3), init_reach=np.inf)
        out = []
        with threadpool_limits(1):
            for p in prims:
                if p.id not in chosen:
                    out.append(dataclasses.replace(p, id=len(out)))
                    continue
                others = [q.params() for q in prims if q.id != p.id]
                res = self.resolution_for(p, grid)
                for params in refine(p.params(), others, sdf_at, cfg, self.delta, res,
                                     self.splits, self.split_min_ratio):
                    out.append(Primitive.make(len(out), *params, stage="multiscale",
                                              category=p.category))
        return {"primitives": tuple(out)}
