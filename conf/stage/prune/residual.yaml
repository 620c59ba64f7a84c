# Adaptive residual pruning (§3.4): classify fill primitives, drop the small ones.
_target_: lightsq.stages.prune.ResidualPrune
p_main: 0.5        # P_M: main when more than this share of its sphere is untouched
p_connector: 0.5   # P_C
p_offcut: 0.5      # P_O
t_main: 1.0        # T_M in voxels (Appendix: V)
t_connector: 1.5   # T_C (1.5 V)
t_offcut: 2.5      # T_O (2.5 V)
discard: true
