# Metrics (§4) and the missed volume by cause, with the carving fill's history: for
# pipelines with a fill (filled_primitives bound to the primitives before pruning).
_target_: lightsq.stages.evaluate.FillEvaluate
clearance: 2.0   # missed voxels this close to a final primitive (voxels) are clearance
check_resolution: null           # as conf/stage/evaluate/default.yaml
check_sign: ${stage.voxelize.sign}
