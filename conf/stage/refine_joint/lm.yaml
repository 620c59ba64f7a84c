# Joint refinement after pruning: every primitive moved at once against the uncarved SDF,
# the union's distance the minimum of the radial distances (Eq. 4), with a penalty where
# two primitives overlap (see lightsq/geometry/joint.py).
_target_: lightsq.stages.refine.JointRefine
iterations: 24       # Gauss-Newton steps of all primitives at once (0: pass through; 8:
                     # IoU -0.002 on the 53, docs/benchmarks.md)
overlap_weight: 1.875 # lambda: weight of the overlap residual against the TSDF matching
                      # (4: mean OR 1.019 on the 53 for IoU -0.005; docs/benchmarks.md)
tau_start: 2.0       # truncation, voxels, annealed down to ...
tau_end: 0.25        # ... this: small, the matching counts misclassified voxels, as
                     # the IoU does (1 with lambda 10: IoU -0.005, OR +0.003 on the 53)
band: 2.0            # residual voxels: the interior and sdf < band * tau_start outside
max_move: 4.0        # voxels: each primitive's axes grow and its centre moves at most this
                     # far (beyond the band nothing would stop a primitive growing)
structural_max_move: 1.0 # voxels the block and regrow primitives may move (0: fixed; 1:
                         # IoU +0.008 on the 53, the structure benchmark all pure still)
