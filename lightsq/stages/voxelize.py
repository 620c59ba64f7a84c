"""voxelize: mesh -> frame, grid, full SDF and TSDF (§3.1, Eq. 1-2)."""

from __future__ import annotations

import logging
from dataclasses import dataclass

from ..geometry import meshsdf
from ..geometry.carve import truncate
from ..geometry.grid import Grid
from ..pipeline import Stage
from ..primitives import Frame
from . import keys

log = logging.getLogger("lightsq")


@dataclass(frozen=True)
class Voxelize(Stage):
    """Normalize the mesh into [-1, 1]^3 and sample its SDF at ``resolution^3`` voxels.

    The mesh is centred on its bounding box and scaled so that its longest half-extent is
    ``1 - margin`` voxels; the TSDF truncation is ``tau = V`` (Eq. 2). Distances are
    exact within ``band`` voxels of the surface and propagated beyond, and inside/outside
    comes from ``sign`` (:mod:`lightsq.geometry.meshsdf`).
    """

    inputs = (keys.MESH,)
    outputs = (keys.FRAME, keys.GRID, keys.SDF, keys.TSDF)
    # 2: exact distances in a band, propagated beyond; winding-number sign; 3: enclosed
    # outside regions checked by the winding number; 4: the band by distance to the
    # sampled voxels' cubes, and raster sweeps carry its closest points beyond; 5: no
    # inside voxel beyond the surface's extents (meshsdf.clip_to_extents)
    version = 5

    resolution: int = 100
    margin: float = 2.0
    sign: str = "auto"
    band: int = 2
    sign_rays: int = 3
    seed: int = 0

    def __call__(self, mesh):
        grid = Grid(int(self.resolution))
        center, scale = meshsdf.normalization(mesh.vertices, grid, self.margin)
        normalized = (mesh.vertices - center) / scale
        sdf, used = meshsdf.signed_distance(normalized, mesh.faces, grid, self.sign, self.band,
                                            self.sign_rays, self.seed)
        if self.sign == "auto" and used == "rays":
            log.warning("voxelize: winding numbers are ambiguous (faces cannot be oriented "
                        "coherently): inside/outside by ray-parity vote")
        else:
            log.info("voxelize: inside/outside by %s", _SIGN_NAMES[used])
        frame = Frame(tuple(float(c) for c in center), float(scale))
        return {keys.FRAME.name: frame, keys.GRID.name: grid, keys.SDF.name: sdf,
                keys.TSDF.name: truncate(sdf, grid.voxel)}


_SIGN_NAMES = {"winding": "generalized winding number", "rays": "ray-parity vote"}
