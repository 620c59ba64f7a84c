# @package _global_
# The Marching-Primitives baseline (Liu et al., CVPR 2023) through the same DAG:
# voxelize -> its own fill (outlier-prior weights, no carving).
defaults:
  - /stage/voxelize: open3d
  - /stage/fill: marching_primitives
  - /stage/export: default
  - /stage/reference: default
  - /stage/evaluate: default

pipeline:
  name: mps
  nodes:
    - {name: voxelize}
    - {name: fill}
    - {name: export}
    - {name: reference}
    - {name: evaluate}
