# The input's visible surface samples for CD and EMD (§4); depends on the mesh alone.
_target_: lightsq.stages.evaluate.Reference
seed: ${seed}
