# Joint refinement after pruning: every primitive moved at once against the uncarved SDF,
# the union's distance the minimum of the radial distances (Eq. 4), with a penalty where
# two primitives overlap (see lightsq/geometry/joint.py).
_target_: lightsq.stages.refine.JointRefine
iterations: 24       # Gauss-Newton steps of all primitives at once (0: pass through; 8:
                     # IoU -0.002 on the 53, docs/benchmarks.md)
overlap_weight: 4.0  # lambda: weight of the overlap residual against the TSDF matching
overlap_offset: 0.5  # voxels: each doubly covered voxel costs at least lambda * offset^2
                     # (0: the plain quadratic, nearly free where the overlap is shallow;
                     # on the 53, lambda 10 with 0 scored OR 1.028, this 1.0195 at IoU
                     # -0.0015, docs/benchmarks.md, The overlap residual's offset)
tau_start: 2.0       # truncation, voxels, annealed down to ...
tau_end: 1.0         # ... this, the single fit's: the matching keeps the distances near
                     # the surface (0.25 with lambda 1.875 scored IoU +0.005 on the fit
                     # grid and -0.003 on a check grid, docs/benchmarks.md)
band: 2.0            # residual voxels: the interior and sdf < band * tau_start outside
max_move: 4.0        # voxels: each primitive's axes grow and its centre moves at most this
                     # far (beyond the band nothing would stop a primitive growing)
structural_max_move: 1.0 # voxels the block and regrow primitives may move (0: fixed; 1:
                         # IoU +0.008 on the 53, the structure benchmark all pure still)
