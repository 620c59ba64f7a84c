# Light-SQ's fill: relaxed weights (Eq. 5) and SDF carving (Eq. 6) after every fit.
_target_: lightsq.stages.fill.CarvingFill
# Fit settings: config.yaml's shared `fit` (fit.w=... changes them everywhere).
fit: ${fit}
max_primitives: 200
min_component_voxels: 30  # components smaller than this stay unfilled
min_radius: 0.5       # ... and so do components whose deepest voxel centre is shallower
                      # (voxels; with prune.t_main=0.5 the plates and rods under ~3 voxels
                      # are filled, docs/benchmarks.md, Thin parts)
min_new_voxels: 20    # an accepted primitive covers at least this many new voxels ...
min_new_share: 0.00075 # ... and at least this share of the shape's interior (the larger
                      # binds: 56 voxels of the median interior of the 53 shared meshes).
                      # A primitive's IoU is its share, so thin shapes get the primitives
                      # bulky ones spared: IoU +0.008, N -2.1 on the 53 against 60 voxels
                      # alone (docs/benchmarks.md); 0: the count alone
min_precision: 0.7    # ... and at least this share of what it covers was still interior
prune_in_loop: true   # skip components by their pruning category inside the loop (§3.4,
prune: ${prune}       # the paper's mode), with config.yaml's shared `prune` thresholds;
                      # false: fit them all and let the prune node filter afterwards
