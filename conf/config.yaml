# lightsq: one run abstracts one mesh. Override anything on the command line, e.g.
#   lightsq input=mesh.glb pipeline=mps stage.fill.max_primitives=50 hydra.run.dir=out/x
defaults:
  - pipeline: carve
  - _self_

# Path of the input mesh (.glb .gltf .obj .ply .stl .off); null abstracts the sample mesh
# shipped inside the package.
input: null
seed: 0
cache:
  enabled: true
  # Relative paths are taken from the directory lightsq is started in.
  dir: outputs/cache

hydra:
  run:
    dir: outputs/runs/${now:%Y-%m-%d_%H-%M-%S_%f}_${pipeline.name}
  job:
    chdir: false
