"""What a preview shows, whichever renderer draws it: the camera and the geometries.

:mod:`lightsq.io.render` (Open3D's offscreen renderer) and :mod:`lightsq.io.raycast`
(Open3D's CPU ray casting) draw the same panels from these: one 3/4 view framing the
input's bounding box, the input in grey, each primitive tessellated as in the GLB
(:func:`lightsq.geometry.superquadric.tessellate`), mapped to the input's coordinates by
the frame, in its GLB colour.
"""

from __future__ import annotations

import numpy as np

from lightsq.io.gltf import primitive_colour
from lightsq.primitives import Abstraction

#: Side of one square panel, pixels.
PANEL = 320
#: Camera direction (towards the eye) for the 3/4 view, in the input's coordinates with
#: +y up (the glTF convention most generators follow).
VIEW_DIR = np.array([0.9, 0.55, 1.5])
UP = np.array([0.0, 1.0, 0.0])
FOV_DEG = 30.0
#: Linear RGB of the input mesh.
INPUT_GREY = (0.45, 0.45, 0.48)


def camera(bounds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eye and centre that frame the bounding box ``(2, 3)`` in a panel."""
    centre = bounds.mean(axis=0)
    radius = max(float(np.linalg.norm(bounds[1] - bounds[0])) / 2.0, 1e-9)
    distance = 0.9 * radius / np.sin(np.radians(FOV_DEG / 2.0))
    return centre + distance * VIEW_DIR / np.linalg.norm(VIEW_DIR), centre


def primitive_meshes(abstraction: Abstraction) -> list[tuple[np.ndarray, np.ndarray, list[float]]]:
    """Each primitive's tessellation in the input's coordinates, with its GLB colour.

    Returns
    -------
    list of (vertices (v, 3) float64, faces (f, 3) int64, rgba)
    """
    from lightsq.geometry import superquadric

    out = []
    for i, prim in enumerate(abstraction.primitives):
        v, f = superquadric.tessellate(*prim.params())
        out.append((abstraction.frame.to_world(v), np.asarray(f, dtype=np.int64),
                    list(primitive_colour(i))))
    return out
