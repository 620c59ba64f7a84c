# The input's own axes: the grid, slice planes and cuts follow the mesh as it is turned
# in its file.
_target_: lightsq.stages.canonicalize.KeepInput
