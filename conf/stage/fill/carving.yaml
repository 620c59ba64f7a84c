# Light-SQ's fill: relaxed weights (Eq. 5) and SDF carving (Eq. 6) after every fit.
_target_: lightsq.stages.fill.CarvingFill
# Fit settings: config.yaml's shared `fit` (fit.w=... changes them everywhere).
fit: ${fit}
max_primitives: 200
min_component_voxels: 30  # components smaller than this stay unfilled
min_radius: 1.0       # ... and so do components whose deepest voxel centre is shallower
min_new_voxels: 20    # an accepted primitive covers at least this many new voxels
                      # (thin parts, prune.t_main=0.5: 0.5 and 40, docs/benchmarks.md)
min_precision: 0.7    # ... and at least this share of what it covers was still interior
prune_in_loop: false  # true: skip components by their pruning category inside the loop,
prune: ${prune}       # ... with config.yaml's shared `prune` thresholds (off: not used)
