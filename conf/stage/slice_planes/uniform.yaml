# Evenly spaced planes on each axis (CoACD-style sampling), for ablation.
_target_: lightsq.stages.structure.UniformPlanes
n_per_axis: 6
