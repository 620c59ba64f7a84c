# @package _global_
# voxelize -> carving fill: Light-SQ without the structure stages (the paper's
# "w/o structure-aware" ablation).
defaults:
  - /stage/canonicalize: min_box
  - /stage/voxelize: open3d
  - /stage/orient: default
  - /stage/fill: carving
  - /stage/budget: greedy
  - /stage/export: default
  - /stage/reference: default
  - /stage/evaluate: fill

pipeline:
  name: carve
  # Each node runs stage.<name>; `inputs`/`outputs` bind its ports to artifact names
  # (an unbound port reads or writes the artifact of its own name).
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
    - name: evaluate
      inputs: {filled_primitives: unbudgeted_primitives}
