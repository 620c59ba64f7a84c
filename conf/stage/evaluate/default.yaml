# Metrics (§4) against the reference samples; the seed is the reference node's.
_target_: lightsq.stages.evaluate.Evaluate
