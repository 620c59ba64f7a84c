# No split: one part per connected component of the interior.
_target_: lightsq.stages.structure.NoSplit
