# Multiscale refinement (§3.5, Eq. 8) of chosen primitives; no targets: nothing refined.
_target_: lightsq.stages.multiscale.GridSplit
targets: []        # ids from this run's primitives.json, or "auto" (the k worst local fits)
k: 3               # how many primitives "auto" refines ...
auto_measure: mean # ... ranked by mean surface error (misfit per unit of surface) | total
delta: 0.04        # dilation of the region, normalized units (2 voxels at 100^3)
voxel_factor: 2.0  # the region is sampled from the mesh with voxels this much finer
max_resolution: 128  # ... but at most this many cells per axis
splits: [2, 1, refit, stack]  # candidates, best local IoU wins: partitions per axis
                   # (1: one partition fitted afresh), refit (the primitive refitted from
                   # its own state), stack (the primitive kept, its residual filled) ...
split_min_ratio: 0.5  # ... along axes at least this share of the longest (0: all axes)
sign: auto         # inside/outside of the region's samples, as stage.voxelize.sign
sign_rays: 3
# The region's fill keeps smaller pieces than the main fill: that detail is the point.
min_component_voxels: 8   # in main-grid voxels (x voxel_factor^3 on the finer grid)
min_radius: 0.5           # main-grid voxels
min_new_voxels: 4         # main-grid voxels
max_failures: 10          # the region's fill stops after this many rejected fits in a row
# Fit settings: config.yaml's shared `fit`, but for its coverage prior: the finer grid
# resolves a generated surface's roughness; with the shared w = 0.02 the fit retreats
# inside it and covers less than the coarse primitive it replaces, so the refinement
# weighs interior misses more (Eq. 5's prior w).
fit: ${fit}
w: 0.1             # replaces fit.w in the region's fits
