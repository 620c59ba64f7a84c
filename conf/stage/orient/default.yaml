# Gives the frame voxelize made in the canonical axes the canonicalize rotation back, so
# every output stays in the input's coordinates. No parameters.
_target_: lightsq.stages.canonicalize.Orient
