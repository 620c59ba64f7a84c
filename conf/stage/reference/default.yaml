# The input's visible surface samples for CD and EMD (§4); depends on the mesh alone.
# Its seed also seeds the primitives' samples in evaluate.
_target_: lightsq.stages.evaluate.Reference
seed: ${seed}
