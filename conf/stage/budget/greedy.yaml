# At most max_primitives primitives (top-level `max_primitives`; null: pass-through):
# greedily drop one or merge two neighbours into one refitted superquadric, whichever
# costs the least voxel IoU, until the budget is met.
_target_: lightsq.stages.budget.GreedyBudget
max_primitives: ${max_primitives}
max_iou_loss: null  # go on past K while those steps cost at most this voxel IoU in all
merge: true         # false: drops only (no merge starts built: much faster)
drop: true          # false: merges only
overlap_cost: 0.0   # a step also costs this times the overlap it adds (share of the union)
# Fit settings of the merged primitives: config.yaml's shared `fit`.
fit: ${fit}
reach: 2.0     # merge only primitives this close (voxels)
max_fits: 4    # new merge fits per step (the likeliest cheap merges first)
# Then the kept primitives are refined together, every one moving (lightsq/geometry/joint.py),
# when the budget removed any: steps (0: none), the overlap penalty's weight and the
# final truncation. The plain quadratic penalty (no offset, lambda 10), not the refinement
# node's (conf/stage/refine_joint/lm.yaml): the budget ranks by IoU and keeps its
# refinement only where it does not lower the IoU, and the offset gives IoU up for less
# overlap.
refine_iterations: 24
overlap_weight: 10.0
refine_tau_end: 1.0
