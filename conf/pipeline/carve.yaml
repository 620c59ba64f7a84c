# @package _global_
# voxelize -> carving fill: Light-SQ without the structure stages (the paper's
# "w/o structure-aware" ablation).
defaults:
  - /stage/canonicalize: min_box
  - /stage/voxelize: open3d
  - /stage/orient: default
  - /stage/fill: carving
  - /stage/export: default
  - /stage/reference: default
  - /stage/evaluate: default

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
    - {name: fill}
    - {name: export}
    - {name: reference}
    - {name: evaluate}
