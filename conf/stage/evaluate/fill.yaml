# Metrics (§4) and the missed volume by cause, with the carving fill's history: for
# pipelines with a fill (filled_primitives bound to the primitives before pruning).
# The check grid's settings are default.yaml's.
defaults:
  - default
  - _self_

_target_: lightsq.stages.evaluate.FillEvaluate
clearance: 2.0   # missed voxels this close to a final primitive (voxels) are clearance
