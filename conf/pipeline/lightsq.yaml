# @package _global_
# The full Light-SQ pipeline: structure-aware split and merge, block -> regrow -> fill,
# residual pruning, joint refinement of all primitives, multiscale refinement of chosen
# primitives.
defaults:
  - /stage/canonicalize: min_box
  - /stage/voxelize: open3d
  - /stage/orient: default
  - /stage/slice_planes: saliency
  - /stage/convex_split: mcts
  - /stage/merge: adaptive
  - /stage/block: default
  - /stage/regrow: default
  - /stage/fill: carving_resume
  - /stage/prune: residual
  - /stage/refine_joint: lm
  - /stage/multiscale: grid_split
  - /stage/budget: greedy
  - /stage/export: default
  - /stage/reference: default
  - /stage/evaluate: fill

pipeline:
  name: lightsq
  nodes:
    - {name: canonicalize}
    - name: voxelize
      inputs: {mesh: canonical_mesh}
      outputs: {frame: canonical_frame}
    - {name: orient}
    - {name: slice_planes}
    - {name: convex_split}
    - {name: merge}
    - {name: block}
    - name: regrow
      outputs: {primitives: regrown_primitives, carved_sdf: regrown_sdf, owner: regrown_owner}
    - name: fill
      inputs: {sdf: regrown_sdf, prior_primitives: regrown_primitives, prior_owner: regrown_owner}
      outputs: {primitives: filled_primitives}
    - name: prune
      outputs: {primitives: pruned_primitives}
    - name: refine_joint
      inputs: {primitives: pruned_primitives}
      outputs: {primitives: joint_primitives}
    - name: multiscale
      inputs: {pruned_primitives: joint_primitives}
      outputs: {primitives: unbudgeted_primitives}
    - {name: budget}
    - {name: export}
    - {name: reference}
    - {name: evaluate}
