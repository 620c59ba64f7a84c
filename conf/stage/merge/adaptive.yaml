# Merge adjacent parts while beta S_curv + gamma S_vol > threshold, best pair first (§3.3.1).
_target_: lightsq.stages.structure.AdaptiveMerge
beta: 0.4        # weight of curvature continuity (Appendix)
gamma: 0.6       # weight of volumetric alignment (Appendix)
threshold: 0.7   # tau_m (Appendix)
h_max: 10.0      # H_max: curvature difference scored as fully discontinuous (1/length)
radius: 3.0      # voxels: surface neighbourhood of the interface for each side's curvature
sigma: 1.0       # voxels: smoothing of the SDF before its curvature
