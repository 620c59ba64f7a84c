# CoACD-style Monte-Carlo tree search over the candidate planes, on voxel parts (§3.3.1).
_target_: lightsq.stages.structure.MCTSSplit
threshold: 0.05       # stop when every part's concavity is below this (normalized units)
max_depth: 3          # cuts planned ahead
iterations: 60        # search iterations per committed cut
min_part_voxels: 125  # parts smaller than this are not cut
max_parts: 32
surface_term: true  # add CoACD's part-surface-to-hull distance, from sub-voxel surface points
seed: ${seed}
