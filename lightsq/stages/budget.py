"""budget: at most ``max_primitives`` primitives, greedily dropped or merged by IoU cost.

The node sits after a pipeline's last primitive-producing node; with ``max_primitives``
and ``max_iou_loss`` both null it passes the primitives through unchanged.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np
from threadpoolctl import threadpool_limits

from ..geometry.budget import BudgetConfig, reduce_to_budget, refine_kept
from ..geometry.fit import FitConfig
from ..geometry.joint import JointConfig
from ..pipeline import Stage
from ..primitives import Primitive
from . import keys


@dataclass(frozen=True)
class GreedyBudget(Stage):
    """Drop a primitive or merge two neighbours (refitted), cheapest IoU first, until at
    most ``max_primitives`` are left (``None``: no count), and on while the steps past it
    cost at most ``max_iou_loss`` in all (voxel IoU, plus ``overlap_cost`` times the
    overlap they add; ``None``: only while a step raises the IoU): a compaction that
    removes what the shape can spare, wherever the count lands. ``merge=False``: drops
    only; ``drop=False``: merges only.

    ``reach`` (voxels): merge only primitives this close; ``max_fits``: new merge fits per
    step; ``fit``: the merged primitives' fit settings. A merged primitive keeps the stage
    and category of the source listed first. Primitives are renumbered ``0..N-1`` in the order of their first source.

    When the budget removed any, the kept primitives are then refined together
    (:func:`~lightsq.geometry.joint.refine_joint`, ``refine_iterations`` steps, 0: none;
    ``overlap_weight`` its lambda, ``refine_tau_end`` its final truncation), every one of
    them moving, structural ones included: the few that are left stand for the whole
    shape, and each merge or drop leaves room its neighbours can take. The refined set is
    kept only if its voxel IoU is not lower (the refinement minimizes its own truncated-SDF
    and overlap cost, not the IoU).
    """

    inputs = (keys.UNBUDGETED_PRIMITIVES, keys.SDF, keys.GRID)
    outputs = (keys.PRIMITIVES,)
    # 2: the fit settings as one FitConfig parameter (the same results); 3: the compiled
    # fitting loop, its damping floored; 4: the joint refinement of what is kept; 5: kept
    # only where it does not lower the IoU; 6: the joint refinement's moves bounded
    version = 6

    max_primitives: int | None = None
    max_iou_loss: float | None = None
    merge: bool = True
    drop: bool = True
    overlap_cost: float = 0.0
    fit: FitConfig = field(default_factory=FitConfig)
    reach: float = 2.0
    max_fits: int = 4
    refine_iterations: int = 8
    overlap_weight: float = 10.0
    refine_tau_end: float = 1.0

    def __call__(self, unbudgeted_primitives, sdf, grid):
        prims = tuple(unbudgeted_primitives)
        if self.max_primitives is None and self.max_iou_loss is None:
            return {keys.PRIMITIVES.name: prims}
        cfg = BudgetConfig(self.max_primitives, self.fit, self.reach, self.max_fits,
                           self.max_iou_loss, self.merge, self.drop,
                           self.overlap_cost)
        with threadpool_limits(1):  # small repeated LM solves, as in the fill
            kept = reduce_to_budget([p.params() for p in prims], np.asarray(sdf), grid, cfg)
            refined = (refine_kept(kept, sdf, grid,
                                   JointConfig(iterations=self.refine_iterations,
                                               overlap_weight=self.overlap_weight,
                                               tau_end=self.refine_tau_end))
                       if self.refine_iterations > 0 and len(kept) < len(prims) else None)
        refine = refined is not None
        kept = refined if refine else kept
        out = []
        for params, sources in kept:
            first = prims[sources[0]]
            if len(sources) == 1 and not refine:
                out.append(dataclasses.replace(first, id=len(out)))
            else:
                out.append(Primitive.make(len(out), *params, stage=first.stage,
                                          category=first.category))
        return {keys.PRIMITIVES.name: tuple(out)}
