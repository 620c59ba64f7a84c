"""block and regrow (§3.3.2 steps 1-2) as stage nodes."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from threadpoolctl import threadpool_limits

from ..geometry.blocks import block_fit, regrow
from ..pipeline import Stage
from ..primitives import Primitive
from . import keys
from .fitparams import FitParams


@dataclass(frozen=True)
class Block(FitParams, Stage):
    """Fit at most one superquadric (K = 1) to each part, on the part's own SDF."""

    inputs = (keys.MERGED_PARTS, keys.SDF, keys.GRID)
    outputs = (keys.BLOCK_PRIMITIVES,)
    version = 2

    min_voxels: int = 20
    min_part_iou: float = 0.0
    settle_ties: bool = True

    def __call__(self, merged_parts, sdf, grid):
        with threadpool_limits(1):
            found, _ = block_fit(np.asarray(merged_parts), np.asarray(sdf), grid,
                                 self.fit_config(), self.min_voxels, self.min_part_iou,
                                 self.settle_ties)
        return {"block_primitives": tuple(Primitive.make(i, *p, stage="block", category="main")
                                    for i, p in enumerate(found))}


@dataclass(frozen=True)
class Regrow(FitParams, Stage):
    """Eq. (7): refit each block primitive against the shape carved by all the others."""

    inputs = (keys.BLOCK_PRIMITIVES, keys.SDF, keys.GRID)
    outputs = (keys.PRIMITIVES, keys.CARVED_SDF, keys.OWNER)
    version = 1

    min_voxels: int = 20

    def __call__(self, block_primitives, sdf, grid):
        block = [p.params() for p in block_primitives]
        with threadpool_limits(1):
            params, moved, carved, owner = regrow(block, np.asarray(sdf), grid,
                                                  self.fit_config(), self.min_voxels)
        prims = tuple(Primitive.make(i, *p, stage="regrow" if m else "block", category="main")
                      for i, (p, m) in enumerate(zip(params, moved)))
        return {"primitives": prims, "carved_sdf": carved, "owner": owner}
