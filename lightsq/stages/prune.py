"""prune: adaptive residual pruning (§3.4) as a cheap node after the fill.

The fill records the raw update history; this node only classifies and filters, so
changing a threshold reruns prune (and what follows it, if the kept primitives change),
nothing upstream.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from ..geometry.prune import MAIN, PruneConfig, prune_history, straddling
from ..pipeline import Stage
from . import keys


@dataclass(frozen=True)
class ResidualPrune(Stage):
    """Classify fill primitives as main / connector / offcut and drop the small ones.

    Block and regrow primitives are main. ``thresholds``: radii in voxels, shares in
    [0, 1] (config.yaml's shared ``prune``).
    ``discard=False`` classifies without dropping anything (the "w/o pruning" row).
    Surviving primitives are renumbered ``0..N-1`` in their original order.

    This post-hoc mode differs from the paper, which skips a component inside the fill
    loop so later fits see it unfilled; that exact mode is the fill's ``prune_in_loop``.
    It approximates that mode where it can: a discarded primitive counts as never having
    carved when the candidates after it are classified.

    ``thin_radius`` (voxels; 0: off): a kept fill primitive whose inscribed radius is below
    it is also dropped when it straddles the merged parts (less than ``part_purity`` of its
    voxels in one part). Thresholds under the Appendix's ``T_M = V`` keep the thin plates
    and rods the voxel IoU needs, but also the thin rings in the creases between parts,
    which belong to neither.
    """

    inputs = (keys.FILLED_PRIMITIVES, keys.FILL_HISTORY, keys.GRID, keys.MERGED_PARTS)
    outputs = (keys.PRIMITIVES,)
    # 4: the thresholds as one PruneConfig parameter (the same results); 5: thin fill
    # primitives straddling the merged parts dropped (thin_radius)
    version = 5

    thresholds: PruneConfig = field(default_factory=PruneConfig)
    discard: bool = True
    thin_radius: float = 1.0
    part_purity: float = 0.9

    def __call__(self, filled_primitives, fill_history, grid, merged_parts):
        fixed = {p.id for p in filled_primitives if p.stage in ("block", "regrow")}
        categories, kept = prune_history(fill_history, fixed, grid.voxel, self.thresholds,
                                         forget_discarded=self.discard)
        if self.discard and self.thin_radius > 0:
            candidates = {p.id: p.params() for p in filled_primitives if p.id in kept}
            kept -= straddling(fill_history, candidates, np.asarray(merged_parts), grid,
                               self.thin_radius, self.part_purity)
        out = []
        for p in filled_primitives:
            if p.id in fixed:
                cat = MAIN
            elif self.discard and p.id not in kept:
                continue
            else:
                cat = categories.get(p.id, p.category)
            out.append(dataclasses.replace(p, id=len(out), category=cat))
        return {keys.PRIMITIVES.name: tuple(out)}
