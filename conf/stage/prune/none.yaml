# No pruning: classify only, keep every primitive (the paper's "w/o pruning" row).
_target_: lightsq.stages.prune.ResidualPrune
thresholds: ${prune}  # the categories still follow config.yaml's shared `prune`
discard: false
