# One superquadric (K = 1) per merged part, on the part's own SDF (§3.3.2 step 1).
_target_: lightsq.stages.blocks.Block
min_voxels: 20  # a part whose fit covers fewer interior voxels gets no primitive
min_part_iou: 0.0  # nor does a part its fit matches worse than this (voxel IoU; 0: off)
settle_ties: true  # turn axes with tied moments (a square section) to the part's sides
# A merged part its fit matches worse than this (voxel IoU) is fitted as the split's
# pieces instead, one superquadric each, when they match it better (0: off).
split_below: 0.5
# Fit settings: config.yaml's shared `fit` (fit.w=... changes them everywhere).
fit: ${fit}
