# Eq. (7): refit each block primitive against the shape carved by all the others.
_target_: lightsq.stages.blocks.Regrow
min_voxels: 20  # a refit covering fewer interior voxels keeps its block state
# Fit settings: the shared `fit` block of config.yaml.
w: ${fit.w}
C: ${fit.C}
normalized_pdf: ${fit.normalized_pdf}
n_iter: ${fit.n_iter}
lm_steps: ${fit.lm_steps}
tau_start: ${fit.tau_start}
tau_end: ${fit.tau_end}
band: ${fit.band}
