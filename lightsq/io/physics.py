"""A physics model of an abstraction: MJCF (MuJoCo) and URDF, one convex mesh per primitive.

The model is one rigid body in the input's coordinates (units read as metres): one
collision mesh per primitive, tessellated in place (superquadrics are convex for
``e1, e2 <= 2``, and the fit keeps them under 1.9, so each mesh is a convex hull's
worth of geometry for the simulator), and the body's mass, centre of mass and inertia
tensor from the primitives' closed-form volumes and second moments at a uniform density
(:mod:`lightsq.geometry.inertia`). The MJCF body has a free joint, so it falls, slides and
tumbles in any scene that includes it; the URDF is a single link.
"""

from __future__ import annotations

import re
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np

from ..geometry import superquadric as sq
from ..geometry.inertia import MassProperties, combine, primitive_mass
from ..primitives import Abstraction

MESHES = "meshes"


def world_primitives(abstraction: Abstraction) -> list[tuple]:
    """Each primitive's ``(shape, scale, rotation, translation)`` in the input's coordinates
    (``world = center + s R_f p``: scales by ``s``, centres mapped, axes turned by the
    frame's rotation ``R_f``)."""
    frame = abstraction.frame
    return [(p.eps, frame.scale * p.a, frame.R @ p.R, frame.to_world(p.t)) for p in abstraction.primitives]


def body_mass(abstraction: Abstraction, density: float) -> MassProperties:
    """The abstraction's mass properties as one rigid body at ``density`` (kg/m³)."""
    return combine(primitive_mass(*params, density) for params in world_primitives(abstraction))


def write_physics(folder, abstraction: Abstraction, density: float, name: str = "body",
                  n_lat: int = 12, n_lon: int = 24) -> dict[str, Path]:
    """Write ``model.xml`` (MJCF), ``model.urdf`` and ``meshes/p<id>.obj`` into ``folder``.

    Parameters
    ----------
    folder : path
        Created if needed.
    abstraction : Abstraction
    density : float
        kg/m³, with the input's units read as metres.
    name : str
        The body's (and the models') name; characters other than letters, digits, ``_``
        and ``-`` become ``_``.
    n_lat, n_lon : int
        Tessellation of each collision mesh.

    Returns
    -------
    dict
        ``{"mjcf": path, "urdf": path}``.
    """
    folder = Path(folder)
    (folder / MESHES).mkdir(parents=True, exist_ok=True)
    name = re.sub(r"[^A-Za-z0-9_-]", "_", name) or "body"
    meshes = []
    for prim, params in zip(abstraction.primitives, world_primitives(abstraction)):
        vertices, faces = sq.tessellate(*params, n_lat=n_lat, n_lon=n_lon)
        mesh = f"p{prim.id}"
        _write_obj(folder / MESHES / f"{mesh}.obj", vertices, faces)
        meshes.append(mesh)
    body = body_mass(abstraction, density)
    paths = {"mjcf": folder / "model.xml", "urdf": folder / "model.urdf"}
    _write_xml(paths["mjcf"], _mjcf(name, meshes, body))
    _write_xml(paths["urdf"], _urdf(name, meshes, body))
    return paths


def _write_obj(path: Path, vertices: np.ndarray, faces: np.ndarray) -> None:
    lines = [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]
    path.write_text("\n".join(lines) + "\n")


def _numbers(values) -> str:
    return " ".join(f"{float(v):.9g}" for v in values)


def _mjcf(name: str, meshes: list[str], body: MassProperties) -> ET.Element:
    root = ET.Element("mujoco", model=name)
    ET.SubElement(root, "compiler", angle="radian", meshdir=MESHES)
    asset = ET.SubElement(root, "asset")
    for mesh in meshes:
        ET.SubElement(asset, "mesh", name=mesh, file=f"{mesh}.obj")
    world = ET.SubElement(root, "worldbody")
    link = ET.SubElement(world, "body", name=name)
    ET.SubElement(link, "freejoint", name=f"{name}_free")
    I = body.inertia
    ET.SubElement(link, "inertial", pos=_numbers(body.center), mass=f"{body.mass:.9g}",
                  fullinertia=_numbers([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]))
    for mesh in meshes:
        ET.SubElement(link, "geom", name=mesh, type="mesh", mesh=mesh)
    return root


def _urdf(name: str, meshes: list[str], body: MassProperties) -> ET.Element:
    root = ET.Element("robot", name=name)
    link = ET.SubElement(root, "link", name=name)
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", xyz=_numbers(body.center), rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=f"{body.mass:.9g}")
    I = body.inertia
    ET.SubElement(inertial, "inertia", ixx=f"{I[0, 0]:.9g}", ixy=f"{I[0, 1]:.9g}",
                  ixz=f"{I[0, 2]:.9g}", iyy=f"{I[1, 1]:.9g}", iyz=f"{I[1, 2]:.9g}",
                  izz=f"{I[2, 2]:.9g}")
    for mesh in meshes:
        for kind in ("visual", "collision"):
            element = ET.SubElement(link, kind, name=mesh)
            ET.SubElement(ET.SubElement(element, "geometry"), "mesh",
                          filename=f"{MESHES}/{mesh}.obj")
    return root


def _write_xml(path: Path, root: ET.Element) -> None:
    ET.indent(root)
    path.write_text(ET.tostring(root, encoding="unicode") + "\n")
