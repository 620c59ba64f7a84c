# Metrics (§4) against the reference samples; the seed is the reference node's.
_target_: lightsq.stages.evaluate.Evaluate
# Also score IoU and OR on a grid of this many voxels per axis (null: not), the interior
# there from the fit grid's distances, the mesh asked only near its surface. One whose
# centres never meet the fit grid's (96 for 100) shows what a fit that suits only the
# fit grid's voxel centres loses. lightsq-bench turns it on (conf/bench.yaml).
check_resolution: null
check_sign: ${stage.voxelize.sign}   # its inside test: the fit grid's
