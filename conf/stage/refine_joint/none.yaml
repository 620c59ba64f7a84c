# No joint refinement: the pruned primitives as they are (the ablation row).
_target_: lightsq.stages.refine.JointRefine
iterations: 0
