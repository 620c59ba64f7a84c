"""block and regrow (§3.3.2 steps 1-2) as stage nodes."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from threadpoolctl import threadpool_limits

from ..geometry.blocks import block_fit, regrow
from ..geometry.fit import FitConfig
from ..pipeline import Stage
from ..primitives import Primitive
from . import keys


@dataclass(frozen=True)
class Block(Stage):
    """Fit at most one superquadric (K = 1) to each merged part, on the part's own SDF; or,
    where a part of two or more pieces is matched worse than ``split_below`` (voxel IoU)
    and its pieces' fits together match it better, one to each of the convex split's
    pieces (:func:`~lightsq.geometry.blocks.block_fit`)."""

    inputs = (keys.MERGED_PARTS, keys.SDF, keys.GRID, keys.PARTS)
    outputs = (keys.BLOCK_PRIMITIVES,)
    # 3: the fit settings as one FitConfig parameter (the same results); 4: the compiled
    # fitting loop, its damping floored
    version = 4

    min_voxels: int = 20
    min_part_iou: float = 0.0
    settle_ties: bool = True
    split_below: float = 0.5
    fit: FitConfig = field(default_factory=FitConfig)

    def __call__(self, merged_parts, sdf, grid, parts):
        with threadpool_limits(1):
            found, _ = block_fit(np.asarray(merged_parts), np.asarray(sdf), grid,
                                 self.fit, self.min_voxels, self.min_part_iou,
                                 self.settle_ties, np.asarray(parts), self.split_below)
        prims = tuple(Primitive.make(i, *p, stage="block", category="main")
                      for i, p in enumerate(found))
        return {keys.BLOCK_PRIMITIVES.name: prims}


@dataclass(frozen=True)
class Regrow(Stage):
    """Eq. (7): refit each block primitive against the shape carved by all the others."""

    inputs = (keys.BLOCK_PRIMITIVES, keys.SDF, keys.GRID)
    outputs = (keys.PRIMITIVES, keys.CARVED_SDF, keys.OWNER)
    # 2: the fit settings as one FitConfig parameter (the same results); 3: the compiled
    # fitting loop, its damping floored
    version = 3

    min_voxels: int = 20
    fit: FitConfig = field(default_factory=FitConfig)

    def __call__(self, block_primitives, sdf, grid):
        block = [p.params() for p in block_primitives]
        with threadpool_limits(1):
            params, moved, carved, owner = regrow(block, np.asarray(sdf), grid,
                                                  self.fit, self.min_voxels)
        prims = tuple(Primitive.make(i, *p, stage="regrow" if m else "block", category="main")
                      for i, (p, m) in enumerate(zip(params, moved)))
        return {keys.PRIMITIVES.name: prims, keys.CARVED_SDF.name: carved, keys.OWNER.name: owner}
