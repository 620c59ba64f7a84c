"""refine_joint: all primitives refitted together against the uncarved SDF (after prune)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from threadpoolctl import threadpool_limits

from ..geometry.fit import SQState
from ..geometry.joint import JointConfig, refine_joint
from ..pipeline import Stage
from ..primitives import Primitive
from . import keys


@dataclass(frozen=True)
class JointRefine(Stage):
    """Move every primitive at once to cover what the carving left, with an overlap
    penalty, block and regrow primitives kept within their parts
    (:mod:`lightsq.geometry.joint`). ``iterations=0`` passes them through."""

    inputs = (keys.PRIMITIVES, keys.SDF, keys.GRID, keys.MERGED_PARTS)
    outputs = (keys.PRIMITIVES,)
    version = 2  # 2: each primitive's axes and centre move at most max_move voxels

    iterations: int = 8
    overlap_weight: float = 10.0
    tau_start: float = 2.0
    tau_end: float = 1.0
    band: float = 2.0
    max_move: float = 4.0
    structural_max_move: float = 0.0
    overlap_offset: float = 0.0

    def config(self) -> JointConfig:
        """The refinement's settings: every field of the node, by name (each is one of
        :class:`JointConfig`'s)."""
        return JointConfig(**{f.name: getattr(self, f.name) for f in dataclasses.fields(self)})

    def __call__(self, primitives, sdf, grid, merged_parts):
        cfg = self.config()
        states = [SQState(p.eps.copy(), np.log(p.a), p.R.copy(), p.t.copy()) for p in primitives]
        with threadpool_limits(1):
            refined = refine_joint(states, np.asarray(sdf), grid, cfg, np.asarray(merged_parts),
                                   [p.stage in ("block", "regrow") for p in primitives])
        out = tuple(dataclasses.replace(p, **_fields(s)) for p, s in zip(primitives, refined))
        return {keys.PRIMITIVES.name: out}


def _fields(state: SQState) -> dict:
    made = Primitive.make(0, state.eps, np.exp(state.log_a), state.R, state.t)
    return {"shape": made.shape, "scale": made.scale, "rotation": made.rotation,
            "translation": made.translation}
