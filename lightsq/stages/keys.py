"""The artifacts that flow between lightsq's stages, in one place."""

from __future__ import annotations

import numpy as np

from ..geometry.grid import Grid
from ..geometry.history import FillHistory
from ..io.mesh import Mesh, SourceFile
from ..pipeline import Key
from ..metrics import Reference
from ..primitives import Frame
from .history import PartGraph

MESH = Key("mesh", Mesh, "input mesh in its own coordinates")
SOURCE = Key("source", SourceFile, "the input file (path and content hash)")
CANONICAL_MESH = Key("canonical_mesh", Mesh, "input mesh turned into the canonical axes (vertices x R)")
ORIENTATION = Key("orientation", np.ndarray, "(3,3) rotation: its columns are the canonical axes in input coordinates")
CANONICAL_FRAME = Key("canonical_frame", Frame, "normalization of the canonical mesh: y = center + scale * p")
FRAME = Key("frame", Frame, "normalization to the input: world = center + scale * R p")
GRID = Key("grid", Grid, "voxel grid over [-1, 1]^3")
SDF = Key("sdf", np.ndarray, "full (unclamped) SDF on the grid, negative inside")
TSDF = Key("tsdf", np.ndarray, "SDF clamped to +-tau (Eq. 2)")
PRIMITIVES = Key("primitives", tuple, "tuple of Primitive in the normalized frame")
CARVED_SDF = Key("carved_sdf", np.ndarray, "SDF after carving every primitive (Eq. 6)")
OWNER = Key("owner", np.ndarray, "(r,r,r) int32: primitive that last carved each voxel, -1")
FILL_HISTORY = Key("fill_history", FillHistory, "per fill attempt: inscribed sphere, who had updated its voxels")
FILES = Key("files", dict, "output file name -> bytes")
METRICS = Key("metrics", dict, "evaluation metrics")
REFERENCE = Key("reference", Reference, "the input's visible surface samples (evaluation frame)")
PLANES = Key("planes", tuple, "candidate cutting planes (slices.Plane), best first")
PARTS = Key("parts", np.ndarray, "(r,r,r) int32 part label per voxel, -1 outside")
PART_GRAPH = Key("part_graph", PartGraph, "adjacency of the parts with merge scores")
BLOCK_PRIMITIVES = Key("block_primitives", tuple, "one Primitive per part (block stage)")
PRIOR_PRIMITIVES = Key("prior_primitives", tuple, "primitives placed before the fill")
PRIOR_OWNER = Key("prior_owner", np.ndarray, "update history of the SDF the fill starts from")
FILLED_PRIMITIVES = Key("filled_primitives", tuple, "primitives before pruning")
MERGED_PARTS = Key("merged_parts", np.ndarray, "(r,r,r) int32 part labels after merging")
PRUNED_PRIMITIVES = Key("pruned_primitives", tuple, "primitives after pruning")
UNBUDGETED_PRIMITIVES = Key("unbudgeted_primitives", tuple, "primitives before the budget")
