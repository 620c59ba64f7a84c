_target_: lightsq.stages.fill.CarvingFill
# Fit settings: the shared `fit` block of config.yaml.
w: ${fit.w}
C: ${fit.C}
normalized_pdf: ${fit.normalized_pdf}
n_iter: ${fit.n_iter}
lm_steps: ${fit.lm_steps}
tau_start: ${fit.tau_start}
tau_end: ${fit.tau_end}
band: ${fit.band}
max_primitives: 200
min_component_voxels: 30  # components smaller than this stay unfilled
min_radius: 1.0       # ... and so do components thinner than this (voxels)
min_new_voxels: 20    # an accepted primitive covers at least this many new voxels
min_precision: 0.7    # ... and at least this share of what it covers was still interior
prune_in_loop: false  # true: skip components by their pruning category inside the loop
prune_p: [0.5, 0.5, 0.5]  # ... shares P_M, P_C, P_O (Appendix: 50 %)
prune_t: [1.0, 1.5, 2.5]  # ... radius thresholds T_M, T_C, T_O in voxels
