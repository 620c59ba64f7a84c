# The carving fill started from the regrown primitives (§3.3.2 step 3): carving.yaml's
# settings, another implementation.
defaults:
  - carving
  - _self_

_target_: lightsq.stages.fill.ResumeFill
