# Structural saliency of axis-aligned slices (§3.3.1): S_i = alpha M~_i + (1 - alpha) dN~_i.
_target_: lightsq.stages.structure.SaliencyPlanes
alpha: 0.7          # weight of the area term (Appendix)
k: 6                # K candidates (Appendix) ...
per_axis: true      # ... per axis (true) or overall (false)
min_spacing: 0.1    # delta, normalized units, between planes on one axis (Appendix)
normalize: global   # how M_i and dN_i are scaled to [0, 1]: global | per_axis
sign: positive      # which M_i count: positive (area dips, necks) | abs
refine_steps: false # a step of the area near a candidate wins over a walk that found none
