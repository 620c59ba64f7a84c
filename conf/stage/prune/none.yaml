# No pruning: classify only, keep every primitive (the paper's "w/o pruning" row).
_target_: lightsq.stages.prune.ResidualPrune
discard: false
