# lightsq: one run abstracts one mesh. Override anything on the command line, e.g.
#   lightsq input=mesh.glb pipeline=mps stage.fill.max_primitives=50 hydra.run.dir=out/x
defaults:
  - pipeline: lightsq
  - _self_

# Path of the input mesh (.glb .gltf .obj .ply .stl .off); null abstracts the sample mesh
# shipped inside the package.
input: null
seed: 0
# At most this many primitives (any pipeline; null: no budget): the budget node greedily
# drops or merges primitives, whichever costs the least voxel IoU (conf/stage/budget).
max_primitives: null
# The superquadric fit's settings (lightsq.geometry.fit.FitConfig), shared by block,
# regrow, fill, budget and multiscale as their `fit: ${fit}` (Appendix: the optimisation
# parameters are the same through all stages).
fit:
  _target_: lightsq.geometry.fit.FitConfig
  w: 0.02               # Eq. (5) coverage prior 1/N~ (Appendix: N~ = 50)
  C: 1.0                # Eq. (5) inside-voxel decay constant
  normalized_pdf: false # true: the matching term is the normalised Gaussian density
  n_iter: 16            # EM iterations per primitive
  lm_steps: 2           # Levenberg-Marquardt steps per EM iteration
  tau_start: 4.0        # fit truncation annealed from this many voxels ...
  tau_end: 1.0          # ... down to this (carving always uses tau = V)
  band: 2.0             # active region: shell |phi| < band * tau around the primitive
# Adaptive residual pruning's thresholds (§3.4; lightsq.geometry.prune.PruneConfig),
# shared by the prune node and the fill's exact in-loop mode (stage.fill.prune_in_loop).
prune:
  _target_: lightsq.geometry.prune.PruneConfig
  p_main: 0.5           # P_M: main when more than this share of its sphere is untouched
  p_connector: 0.5      # P_C
  p_offcut: 0.5         # P_O
  t_main: 0.5           # T_M in voxels (Appendix: V, on the true inscribed radius, which the
                        # deepest voxel centre reads up to V/2 short: 0.5 keeps plates and
                        # rods under ~3 voxels, see docs/benchmarks.md, Thin parts)
  t_connector: 1.5      # T_C (1.5 V)
  t_offcut: 2.5         # T_O (2.5 V)
# Render preview.png (the input beside its primitives) into the run folder.
preview: true
# Progress lines on stderr while the stages run (only when stderr is a terminal).
quiet: false
# physics=true (short for physics.enabled=true) also writes physics/model.xml (MJCF) and
# physics/model.urdf: one rigid body, one convex collision mesh per primitive.
physics:
  enabled: false
  density: 1000.0       # kg/m^3, the input's units read as metres
  n_lat: 12             # collision mesh tessellation: latitude bands ...
  n_lon: 24             # ... and longitude segments per primitive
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
  # The console shows warnings only: stage lines come from the progress display on stderr
  # (on a terminal), the summary on stdout; lightsq.log in the run folder keeps every line.
  job_logging:
    handlers:
      console:
        level: WARNING
  help:
    app_name: lightsq
    header: |
      lightsq: abstract a triangle mesh into superquadrics (Light-SQ).
    footer: |
      lightsq --cfg job [ARGS]   prints the whole resolved config; --hydra-help Hydra's own flags.
    template: |
      ${hydra.help.header}
      Usage: lightsq [MESH] [KEY=VALUE ...]
             lightsq view RUN_FOLDER

      MESH (.glb .gltf .obj .ply .stl .off) is any path, spaces and non-ASCII included
      (the same as input=PATH); without one, the sample mesh shipped in the package.

      Pipelines (pipeline=NAME):
        lightsq       the full method: slices, convex split, merge, block, regrow, fill,
                      prune, multiscale (default)
        carve         voxelize and the carving fill only (faster; no structure stages)
        one_per_hull  one superquadric per merged convex part
        mps           Marching-Primitives, the baseline

      Main options:
        hydra.run.dir=DIR                 the run folder (default outputs/runs/<time>_<pipeline>)
        stage.voxelize.resolution=100     SDF grid resolution per axis
        fit.w=0.02                        coverage prior (smaller: fewer, larger primitives)
        stage/convex_split=coacd          swap one stage's implementation (stage/NODE=IMPL)
        stage.multiscale.targets=auto     refine the worst-fitting primitives (or [3,7])
        physics=true physics.density=1000 also write physics/model.xml (MJCF) and model.urdf
        preview=false                     no preview.png
        quiet=true                        no progress lines on stderr
        cache.dir=DIR cache.enabled=false the stage cache
        --config-dir DIR                  add a folder of your own configs (pipeline/NAME.yaml ...)

      Examples:
        lightsq chair.glb
        lightsq "my chair.glb" pipeline=carve hydra.run.dir=outputs/chair
        lightsq mesh.ply stage/fill=marching_primitives stage.voxelize.resolution=64
        lightsq mesh.obj physics=true physics.density=700

      Config groups and their options:
      $APP_CONFIG_GROUPS

      ${hydra.help.footer}
