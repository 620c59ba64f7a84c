# @package _global_
# voxelize -> carving fill: Light-SQ without the structure stages (the paper's
# "w/o structure-aware" ablation).
defaults:
  - /stage/voxelize: open3d
  - /stage/fill: carving
  - /stage/export: default
  - /stage/reference: default
  - /stage/evaluate: default

pipeline:
  name: carve
  # Each node runs stage.<name>; `inputs`/`outputs` bind its ports to artifact names
  # (an unbound port reads or writes the artifact of its own name).
  nodes:
    - {name: voxelize}
    - {name: fill}
    - {name: export}
    - {name: reference}
    - {name: evaluate}
