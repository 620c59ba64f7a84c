# Adaptive residual pruning (§3.4): classify fill primitives, drop the small ones.
_target_: lightsq.stages.prune.ResidualPrune
thresholds: ${prune}  # config.yaml's shared `prune` (prune.t_main=... etc.)
discard: true
