# No merging: keep the split's parts.
_target_: lightsq.stages.structure.NoMerge
