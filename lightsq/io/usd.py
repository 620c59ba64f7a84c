"""``primitives.usda``: the abstraction as a USD stage (written with usd-core).

Layout::

    /lightsq                      Xform, the default prim; lightsq:frameCenter, lightsq:frameScale
        /sq_<id>_<stage>          Mesh, one per superquadric, tessellated in the input's coordinates

Each superquadric prim carries its parameters as custom attributes, exactly as in
``primitives.json`` (normalized frame): ``lightsq:id`` (int), ``lightsq:shape`` (double2,
ε1 ε2), ``lightsq:scale`` (double3), ``lightsq:rotation`` (matrix3d, the same rows as the
JSON, so its columns are the primitive's axes), ``lightsq:translation`` (double3),
``lightsq:stage`` and ``lightsq:category`` (tokens), and ``lightsq:volume`` (double, in the
input's units³). Points are baked in the input's coordinates (``world = center + scale·p``)
with identity transforms, so the stage overlays the input mesh like ``primitives.glb``;
the stage says ``upAxis = "Y"`` as glTF does, since the input's own up axis is unknown.
"""

from __future__ import annotations

import numpy as np

from lightsq.geometry import superquadric
from lightsq.io.gltf import _colour
from lightsq.primitives import Abstraction

#: The attribute namespace of every custom attribute written here.
NAMESPACE = "lightsq"


def primitives_usda(abstraction: Abstraction, n_lat: int = 24, n_lon: int = 48) -> bytes:
    """USD text (``.usda``) of the abstraction: one Mesh prim per superquadric.

    Parameters
    ----------
    abstraction : Abstraction
    n_lat, n_lon : int
        Tessellation resolution passed to :func:`superquadric.tessellate`.

    Returns
    -------
    bytes
        UTF-8 ``.usda`` text; identical for identical input.
    """
    from pxr import Gf, Sdf, Usd, UsdGeom, Vt  # imported here: usd-core takes ~0.4 s to load

    frame = abstraction.frame
    center = np.asarray(frame.center, dtype=np.float64)
    s = float(frame.scale)
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    root = UsdGeom.Xform.Define(stage, f"/{NAMESPACE}")
    stage.SetDefaultPrim(root.GetPrim())

    def attr(prim, name, kind, value):
        prim.CreateAttribute(f"{NAMESPACE}:{name}", kind, custom=True).Set(value)

    attr(root.GetPrim(), "frameCenter", Sdf.ValueTypeNames.Double3, Gf.Vec3d(*center))
    attr(root.GetPrim(), "frameScale", Sdf.ValueTypeNames.Double, s)
    for i, prim in enumerate(abstraction.primitives):
        v, f = superquadric.tessellate(*prim.params(), n_lat=n_lat, n_lon=n_lon)
        v = (center + s * v).astype(np.float32)
        mesh = UsdGeom.Mesh.Define(stage, f"/{NAMESPACE}/sq_{prim.id}_{prim.stage}")
        mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(v))
        mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(f), 3, dtype=np.int32)))
        mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(f.astype(np.int32).ravel()))
        mesh.CreateOrientationAttr(UsdGeom.Tokens.rightHanded)  # counter-clockwise from outside
        mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
        mesh.CreateExtentAttr(Vt.Vec3fArray([Gf.Vec3f(*map(float, v.min(0))), Gf.Vec3f(*map(float, v.max(0)))]))
        mesh.CreateDisplayColorAttr(Vt.Vec3fArray([Gf.Vec3f(*_colour(i)[:3])]))
        p = mesh.GetPrim()
        attr(p, "id", Sdf.ValueTypeNames.Int, int(prim.id))
        attr(p, "shape", Sdf.ValueTypeNames.Double2, Gf.Vec2d(*prim.shape))
        attr(p, "scale", Sdf.ValueTypeNames.Double3, Gf.Vec3d(*prim.scale))
        attr(p, "rotation", Sdf.ValueTypeNames.Matrix3d, Gf.Matrix3d(*np.ravel(prim.rotation)))
        attr(p, "translation", Sdf.ValueTypeNames.Double3, Gf.Vec3d(*prim.translation))
        attr(p, "stage", Sdf.ValueTypeNames.Token, prim.stage)
        attr(p, "category", Sdf.ValueTypeNames.Token, prim.category)
        attr(p, "volume", Sdf.ValueTypeNames.Double, superquadric.volume(prim.shape, prim.scale) * s ** 3)
    return stage.GetRootLayer().ExportToString().encode("utf-8")
