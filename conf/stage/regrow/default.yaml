# Eq. (7): refit each block primitive against the shape carved by all the others.
_target_: lightsq.stages.blocks.Regrow
min_voxels: 20  # a refit covering fewer interior voxels keeps its block state
# Fit settings: config.yaml's shared `fit` (fit.w=... changes them everywhere).
fit: ${fit}
