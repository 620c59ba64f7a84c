# @package _global_
# The Marching-Primitives baseline (Liu et al., CVPR 2023) through the same DAG:
# voxelize -> its own fill (outlier-prior weights, no carving).
defaults:
  - /stage/canonicalize: min_box
  - /stage/voxelize: open3d
  - /stage/orient: default
  - /stage/fill: marching_primitives
  - /stage/budget: greedy
  - /stage/export: default
  - /stage/reference: default
  - /stage/evaluate: default

pipeline:
  name: mps
  nodes:
    - {name: canonicalize}
    - name: voxelize
      inputs: {mesh: canonical_mesh}
      outputs: {frame: canonical_frame}
    - {name: orient}
    - name: fill
      outputs: {primitives: unbudgeted_primitives}
    - {name: budget}
    - {name: export}
    - {name: reference}
    - {name: evaluate}
