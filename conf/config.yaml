# lightsq: one run abstracts one mesh. Override anything on the command line, e.g.
#   lightsq input=mesh.glb pipeline=mps stage.fill.max_primitives=50 hydra.run.dir=out/x
defaults:
  - pipeline: lightsq
  - _self_

# Path of the input mesh (.glb .gltf .obj .ply .stl .off); null abstracts the sample mesh
# shipped inside the package.
input: null
seed: 0
# The superquadric fit's settings, shared by block, regrow and fill (Appendix: the
# optimisation parameters are the same through all three stages).
fit:
  w: 0.02               # Eq. (5) coverage prior 1/N~ (Appendix: N~ = 50)
  C: 1.0                # Eq. (5) inside-voxel decay constant
  normalized_pdf: false # true: the matching term is the normalised Gaussian density
  n_iter: 16            # EM iterations per primitive
  lm_steps: 2           # Levenberg-Marquardt steps per EM iteration
  tau_start: 4.0        # fit truncation annealed from this many voxels ...
  tau_end: 1.0          # ... down to this (carving always uses tau = V)
  band: 2.0             # active region: shell |phi| < band * tau around the primitive
cache:
  enabled: true
  # Relative paths are taken from the directory lightsq is started in.
  dir: outputs/cache

hydra:
  run:
    dir: outputs/runs/${now:%Y-%m-%d_%H-%M-%S_%f}_${pipeline.name}
  job:
    name: lightsq
    chdir: false
