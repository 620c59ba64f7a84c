"""``primitives.usda``: the abstraction as a USD stage, written as ``.usda`` text.

Layout::

    /lightsq                      Xform, the default prim; lightsq:frameCenter, lightsq:frameScale,
                                  lightsq:frameRotation (matrix3d, the JSON frame's rows)
        /sq_<id>_<stage>          Mesh, one per superquadric, tessellated in the input's coordinates

Each superquadric prim carries its parameters as custom attributes, exactly as in
``primitives.json`` (normalized frame): ``lightsq:id`` (int), ``lightsq:shape`` (double2,
ε1 ε2), ``lightsq:scale`` (double3), ``lightsq:rotation`` (matrix3d, the same rows as the
JSON, so its columns are the primitive's axes), ``lightsq:translation`` (double3),
``lightsq:stage`` and ``lightsq:category`` (tokens), and ``lightsq:volume`` (double, in the
input's units³). Points are baked in the input's coordinates (``world = center + scale·R_f p``)
with identity transforms, so the stage overlays the input mesh like ``primitives.glb``;
the stage says ``upAxis = "Y"`` as glTF does, since the input's own up axis is unknown.

The text is written directly rather than through usd-core's ``Sdf`` API: the layout is
fixed and small, and loading usd-core costs ~0.25 s per process, which a rerun after a
threshold change would pay every time. The tests open the result with usd-core.
"""

from __future__ import annotations

import numpy as np

from lightsq.geometry import superquadric
from lightsq.io.gltf import primitive_colour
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
    frame = abstraction.frame
    center = np.asarray(frame.center, dtype=np.float64)
    s = float(frame.scale)
    ns = NAMESPACE
    out = ["#usda 1.0", "(", f'    defaultPrim = "{ns}"', '    upAxis = "Y"', ")", "",
           f'def Xform "{ns}"', "{",
           f"    custom double3 {ns}:frameCenter = {_tuple(center)}",
           f"    custom double {ns}:frameScale = {_num(s)}",
           f"    custom matrix3d {ns}:frameRotation = ( {', '.join(_tuple(row) for row in frame.rotation)} )"]
    counts = indices = None
    for i, prim in enumerate(abstraction.primitives):
        v, f = superquadric.tessellate(*prim.params(), n_lat=n_lat, n_lon=n_lon)
        if indices is None:  # the triangles depend on the resolution only: text made once
            counts = ", ".join(["3"] * len(f))
            indices = ", ".join(map(str, f.ravel().tolist()))
        v = frame.to_world(v).astype(np.float32)
        rot = ", ".join(_tuple(row) for row in prim.rotation)
        volume = superquadric.volume(prim.shape, prim.scale) * s ** 3
        out += ["", f'    def Mesh "sq_{prim.id}_{prim.stage}"', "    {",
                f"        float3[] extent = [{_points(np.stack([v.min(0), v.max(0)]))}]",
                f"        int[] faceVertexCounts = [{counts}]",
                f"        int[] faceVertexIndices = [{indices}]",
                f'        custom token {ns}:category = "{prim.category}"',
                f"        custom int {ns}:id = {int(prim.id)}",
                f"        custom matrix3d {ns}:rotation = ( {rot} )",
                f"        custom double3 {ns}:scale = {_tuple(prim.scale)}",
                f"        custom double2 {ns}:shape = {_tuple(prim.shape)}",
                f'        custom token {ns}:stage = "{prim.stage}"',
                f"        custom double3 {ns}:translation = {_tuple(prim.translation)}",
                f"        custom double {ns}:volume = {_num(volume)}",
                '        uniform token orientation = "rightHanded"',   # counter-clockwise from outside
                f"        point3f[] points = [{_points(v)}]",
                f"        color3f[] primvars:displayColor = [{_tuple(primitive_colour(i)[:3])}]",
                '        uniform token subdivisionScheme = "none"',
                "    }"]
    out += ["}", ""]
    return "\n".join(out).encode("utf-8")


def _num(x) -> str:
    """A double as the shortest text that reads back to the same value."""
    return repr(float(x))


def _tuple(values) -> str:
    return "(" + ", ".join(_num(x) for x in values) + ")"


def _points(v: np.ndarray) -> str:
    """float32 points; 9 significant digits read back to the same float32."""
    return ", ".join(["(%.9g, %.9g, %.9g)"] * len(v)) % tuple(v.ravel().tolist())
