# @package _global_
# No pruning: classify only, keep every primitive (the paper's "w/o pruning" row). The
# fill then fits every candidate too: its in-loop pruning is off.
stage:
  prune:
    _target_: lightsq.stages.prune.ResidualPrune
    thresholds: ${prune}  # the categories still follow config.yaml's shared `prune`
    discard: false
  fill:
    prune_in_loop: false
