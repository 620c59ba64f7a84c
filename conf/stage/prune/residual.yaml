# Adaptive residual pruning (§3.4): classify fill primitives, drop the small ones.
_target_: lightsq.stages.prune.ResidualPrune
thresholds: ${prune}  # config.yaml's shared `prune` (prune.t_main=... etc.)
discard: true
thin_radius: 1.0      # voxels: kept fill primitives thinner than this (inscribed radius) go
part_purity: 0.9      # ... when less than this share of them lies in one merged part
