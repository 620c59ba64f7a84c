# @package _global_
# One superquadric per merged part: block only, no regrow, no fill (Table 5, "One-per-CH").
defaults:
  - /stage/canonicalize: min_box
  - /stage/voxelize: open3d
  - /stage/orient: default
  - /stage/slice_planes: saliency
  - /stage/convex_split: mcts
  - /stage/merge: adaptive
  - /stage/block: default
  - /stage/budget: greedy
  - /stage/export: default
  - /stage/reference: default
  - /stage/evaluate: default

stage:
  block:
    split_below: 0.0  # one per merged part, as in the table: never its pieces

pipeline:
  name: one_per_hull
  nodes:
    - {name: canonicalize}
    - name: voxelize
      inputs: {mesh: canonical_mesh}
      outputs: {frame: canonical_frame}
    - {name: orient}
    - {name: slice_planes}
    - {name: convex_split}
    - {name: merge}
    - name: block
      outputs: {block_primitives: unbudgeted_primitives}
    - {name: budget}
    - {name: export}
    - {name: reference}
    - {name: evaluate}
