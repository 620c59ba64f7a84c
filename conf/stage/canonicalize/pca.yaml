# The surface's principal axes (area-weighted second moments), ordered and signed closest
# to the input's axes. Turns every asset, upright ones too, and is arbitrary where the
# variances tie (a cube, a sphere): a baseline for `min_box`.
_target_: lightsq.stages.canonicalize.PrincipalAxes
