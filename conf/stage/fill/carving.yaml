_target_: lightsq.stages.fill.CarvingFill
w: 0.02               # Eq. (5) coverage prior 1/N~ (Appendix: N~ = 50)
C: 1.0                # Eq. (5) inside-voxel decay constant
normalized_pdf: false # true: matching term is the normalised Gaussian density
n_iter: 16            # EM iterations per primitive
lm_steps: 2           # Levenberg-Marquardt steps per EM iteration
tau_start: 4.0        # fit truncation annealed from this many voxels ...
tau_end: 1.0          # ... down to this (carving always uses tau = V)
band: 2.0             # active region: primitive's box grown by band * tau
max_primitives: 200
min_component_voxels: 30  # components smaller than this stay unfilled
min_radius: 1.0       # ... and so do components thinner than this (voxels)
min_new_voxels: 20    # an accepted primitive covers at least this many new voxels
min_precision: 0.7    # ... and at least this share of what it covers was still interior
