# The coacd package (Wei et al. 2022) on the normalized mesh; its convex parts are
# voxelized into the same label volume as the MCTS split.
_target_: lightsq.stages.structure.CoACDSplit
threshold: 0.05        # CoACD's concavity threshold
max_convex_hull: -1    # -1: no limit
preprocess_mode: auto  # CoACD's manifold pre-processing: auto | on | off
resolution: 2000       # CoACD's surface sampling resolution
mcts_iterations: 150
seed: ${seed}
