"""The input mesh split by primitive: face ownership and ``parts.glb``.

Ownership
---------
Every face of the input goes to exactly one primitive: the one whose radial SDF (Eq. 4)
is smallest at the face's centroid, evaluated in the normalized frame. A face inside one
or more primitives so goes to the one it lies deepest in; a face outside all of them to
the nearest by radial distance. Only an abstraction without primitives leaves faces
unowned (and ``parts.glb`` is then an empty scene).

The *local fit error* of a primitive is the area-weighted mean of ``|phi|`` over the
centroids of the faces it owns, in the input's units: how far, on average, its piece of
the input surface is from its own surface.

Writers
-------
* :func:`parts_glb` takes bare geometry (what :func:`lightsq.io.load_mesh` returns, after
  repair): one node and mesh per primitive, with smooth normals of the whole mesh, and
  the primitive's colour as in ``primitives.glb``.
* :func:`gltf_parts_glb` takes a ``.glb`` / ``.gltf`` file and keeps what it carries:
  every triangle primitive of the default scene has its index buffer split by owner,
  and each piece keeps its material and all its vertex attributes (UVs, colours,
  tangents) with the vertices it uses; materials, textures, samplers and images are
  copied (external images are embedded). Node transforms are baked into positions,
  normals and tangents. Skinning attributes and morph targets are dropped (the parts
  carry no skeleton), as are points and lines.

Both write one node per primitive that owns at least one face, named like the primitive
in ``primitives.glb`` (``sq_<id>_<stage>``), in the input's own coordinates, with
``extras`` = ``{"primitive_id", "stage", "category", "faces", "fit_error"}``.
"""

from __future__ import annotations

import base64
import copy
import json
import mimetypes
import struct
from pathlib import Path

import numpy as np
from scipy.spatial.distance import cdist

from lightsq.geometry import superquadric
from lightsq.io.gltf import (Buffers, GLTFError, parse_glb, parse_gltf_json, primitive_colour,
                             resolve_uri, scene_instances, triangles_of, vertex_normals)
from lightsq.primitives import Abstraction

#: Attributes that only make sense with a skeleton, which the parts do not carry.
_SKIN_PREFIXES = ("JOINTS_", "WEIGHTS_")
#: Extensions that change how geometry decodes; the reader refuses files requiring them.
_GEOMETRY_EXTENSIONS = {"KHR_draco_mesh_compression", "EXT_meshopt_compression", "KHR_mesh_quantization"}
_COMPONENT = {np.dtype("int8"): 5120, np.dtype("uint8"): 5121, np.dtype("int16"): 5122,
              np.dtype("uint16"): 5123, np.dtype("uint32"): 5125, np.dtype("float32"): 5126}
_TYPE = {1: "SCALAR", 2: "VEC2", 3: "VEC3", 4: "VEC4"}
_ARRAY_BUFFER, _ELEMENT_ARRAY_BUFFER = 34962, 34963


# --------------------------------------------------------------------------- ownership


def _centroids_areas(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    tri = np.asarray(vertices, dtype=np.float64)[np.asarray(faces, dtype=np.int64)]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    return tri.mean(axis=1), area


def face_owners(vertices: np.ndarray, faces: np.ndarray, abstraction: Abstraction) -> tuple[np.ndarray, np.ndarray]:
    """The primitive that owns each face, and the radial distance to it.

    Parameters
    ----------
    vertices : (n, 3) float
        In the input's coordinates.
    faces : (m, 3) int
    abstraction : Abstraction

    Returns
    -------
    owner : (m,) int64
        Index into ``abstraction.primitives`` (not the primitive id); -1 only when there
        are no primitives.
    phi : (m,) float64
        The owner's radial SDF at the face centroid, in the input's units (negative
        inside).
    """
    return _owners(_centroids_areas(vertices, faces)[0], abstraction)


def _owners(centroids: np.ndarray, abstraction: Abstraction) -> tuple[np.ndarray, np.ndarray]:
    """:func:`face_owners` from the face centroids (input coordinates)."""
    p = abstraction.frame.to_normalized(centroids)
    owner = np.full(len(p), -1, dtype=np.int64)
    best = np.full(len(p), np.inf)
    prims = abstraction.primitives
    if prims:
        centres = np.array([q.t for q in prims], dtype=np.float64)
        reach = np.array([np.linalg.norm(q.a) for q in prims])
        params = [q.params() for q in prims]
        for rows in range(0, len(p), _CHUNK):
            part = slice(rows, rows + _CHUNK)
            owner[part], best[part] = _nearest(p[part], centres, reach, params)
    return owner, best * float(abstraction.frame.scale)


#: Faces per block in :func:`face_owners` (bounds the (faces, primitives) table).
_CHUNK = 16384


def _nearest(p: np.ndarray, centres: np.ndarray, reach: np.ndarray, params: list):
    """Index of the smallest radial SDF at each point (the first on ties), and its value.

    ``centres``, ``reach`` (``|a|``, the half-diagonal of a box) and ``params`` describe
    the primitives. A primitive's surface lies in its box, so ``phi >= |p - t| - |a|``.
    Each point first takes the primitive with the lowest such bound, nearly always its
    owner; the bound then rules out almost every other primitive before its SDF is
    evaluated. An exact tie goes to the lower index, as a scan in order would give it.
    """
    bound = cdist(p, centres) - reach
    owner = np.argmin(bound, axis=1)
    best = np.empty(len(p))
    for k in np.unique(owner):
        mine = np.flatnonzero(owner == k)
        best[mine] = superquadric.radial_sdf(p[mine], *params[k])
    bound[np.arange(len(p)), owner] = np.inf
    ks, faces = np.nonzero((bound <= best[:, None]).T)  # grouped by primitive, in order
    for k, at, n in zip(*np.unique(ks, return_index=True, return_counts=True), strict=True):
        cand = faces[at:at + n]
        phi = superquadric.radial_sdf(p[cand], *params[k])
        wins = (phi < best[cand]) | ((phi == best[cand]) & (k < owner[cand]))
        owner[cand[wins]], best[cand[wins]] = k, phi[wins]
    return owner, best


def fit_errors(owner: np.ndarray, phi: np.ndarray, area: np.ndarray, n: int) -> np.ndarray:
    """``(n,)`` area-weighted mean ``|phi|`` per primitive over its faces; NaN if it owns none."""
    valid = owner >= 0
    weight = np.bincount(owner[valid], weights=area[valid], minlength=n)
    total = np.bincount(owner[valid], weights=area[valid] * np.abs(phi[valid]), minlength=n)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(weight > 0, total / np.where(weight > 0, weight, 1.0), np.nan)


def _part_node(abstraction: Abstraction, k: int, mesh: int, faces: int, error: float) -> dict:
    prim = abstraction.primitives[k]
    return {"name": f"sq_{prim.id}_{prim.stage}", "mesh": mesh, "extras": {
        "primitive_id": prim.id, "stage": prim.stage, "category": prim.category,
        "faces": int(faces), "fit_error": float(error) if np.isfinite(error) else None}}


# --------------------------------------------------------------------------- GLB assembly


class _Builder:
    """Buffer views and accessors of one binary chunk, 4-byte aligned throughout."""

    def __init__(self) -> None:
        self.blob = bytearray()
        self.views: list[dict] = []
        self.accessors: list[dict] = []

    def view(self, data: bytes, target: int | None = None, stride: int | None = None) -> int:
        v = {"buffer": 0, "byteOffset": len(self.blob), "byteLength": len(data)}
        if target is not None:
            v["target"] = target
        if stride is not None:
            v["byteStride"] = stride
        self.views.append(v)
        self.blob.extend(data)
        self.blob.extend(b"\x00" * (-len(self.blob) % 4))
        return len(self.views) - 1

    def attribute(self, arr: np.ndarray, normalized: bool = False, bounds: bool = False) -> int:
        """A vertex attribute ``(count, c)``; elements padded to 4 bytes as glTF requires."""
        arr = np.ascontiguousarray(arr, dtype=np.dtype(arr.dtype.type).newbyteorder("<"))
        count, ncomp = arr.shape
        elem = arr.dtype.itemsize * ncomp
        stride = elem + (-elem % 4)
        if stride == elem:
            data, view_stride = arr.tobytes(), None
        else:  # e.g. normalized uint8 VEC2 UVs: pad every element to 4 bytes
            padded = np.zeros((count, stride), dtype=np.uint8)
            padded[:, :elem] = arr.view(np.uint8).reshape(count, elem)
            data, view_stride = padded.tobytes(), stride
        acc = {"bufferView": self.view(data, _ARRAY_BUFFER, view_stride),
               "componentType": _COMPONENT[np.dtype(arr.dtype.type)],
               "count": int(count), "type": _TYPE[ncomp]}
        if normalized:
            acc["normalized"] = True
        if bounds:  # required for POSITION
            acc["min"] = [float(x) for x in arr.min(axis=0)]
            acc["max"] = [float(x) for x in arr.max(axis=0)]
        self.accessors.append(acc)
        return len(self.accessors) - 1

    def indices(self, faces: np.ndarray) -> int:
        data = np.ascontiguousarray(faces, dtype="<u4").ravel()
        self.accessors.append({"bufferView": self.view(data.tobytes(), _ELEMENT_ARRAY_BUFFER),
                               "componentType": 5125, "count": int(data.size), "type": "SCALAR"})
        return len(self.accessors) - 1

    def glb(self, doc: dict) -> bytes:
        """Pack ``doc`` (without views, accessors, buffers) and the binary chunk."""
        doc = dict(doc)
        for name, items in (("bufferViews", self.views), ("accessors", self.accessors)):
            if items:
                doc[name] = items
        if self.blob:
            doc["buffers"] = [{"byteLength": len(self.blob)}]
        js = json.dumps(doc, separators=(",", ":"), allow_nan=False).encode("utf-8")
        js += b" " * (-len(js) % 4)
        out = bytearray(struct.pack("<III", 0x46546C67, 2, 0))
        out += struct.pack("<II", len(js), 0x4E4F534A) + js
        if self.blob:
            out += struct.pack("<II", len(self.blob), 0x004E4942) + bytes(self.blob)
        struct.pack_into("<I", out, 8, len(out))
        return bytes(out)


def _scene(abstraction: Abstraction, nodes: list[dict], n_faces: int, source: str) -> dict:
    frame = abstraction.frame
    scene = {"name": "lightsq parts", "extras": {
        "frame": frame.record(),
        "source": source, "faces": int(n_faces)}}
    if nodes:
        scene["nodes"] = list(range(len(nodes)))
    doc = {"asset": {"version": "2.0", "generator": "lightsq parts"}, "scene": 0, "scenes": [scene]}
    if nodes:
        doc["nodes"] = nodes
    return doc


# --------------------------------------------------------------------------- geometry only


def parts_glb(vertices: np.ndarray, faces: np.ndarray, abstraction: Abstraction, source: str = "") -> bytes:
    """Binary glTF of the mesh split by face owner (geometry and normals only).

    Parameters
    ----------
    vertices : (n, 3) float
        In the input's coordinates.
    faces : (m, 3) int
    abstraction : Abstraction
    source : str
        Recorded in the scene's ``extras`` (e.g. the input file's name).

    Returns
    -------
    bytes
        A GLB with one node per primitive that owns at least one face.
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    centroids, area = _centroids_areas(vertices, faces)
    owner, phi = _owners(centroids, abstraction)
    errors = fit_errors(owner, phi, area, len(abstraction.primitives))
    normals = vertex_normals(vertices, faces).astype(np.float32)
    b, nodes, meshes, materials = _Builder(), [], [], []
    for k in range(len(abstraction.primitives)):
        mine = faces[owner == k]
        if not len(mine):
            continue
        used, local = np.unique(mine, return_inverse=True)
        pos = b.attribute(vertices[used].astype(np.float32), bounds=True)
        nrm = b.attribute(normals[used])
        idx = b.indices(local.reshape(-1, 3))
        name = f"sq_{abstraction.primitives[k].id}"
        materials.append({"name": name, "pbrMetallicRoughness": {
            "baseColorFactor": primitive_colour(k), "metallicFactor": 0.0, "roughnessFactor": 0.8}})
        meshes.append({"name": name, "primitives": [{
            "attributes": {"POSITION": pos, "NORMAL": nrm}, "indices": idx,
            "material": len(materials) - 1, "mode": 4}]})
        nodes.append(_part_node(abstraction, k, len(meshes) - 1, len(mine), errors[k]))
    doc = _scene(abstraction, nodes, len(faces), source)
    if meshes:
        doc["meshes"], doc["materials"] = meshes, materials
    return b.glb(doc)


# --------------------------------------------------------------------------- glTF input


def _instances(doc: dict) -> list[tuple[np.ndarray, dict]]:
    """``(world matrix, mesh primitive)`` for every triangle primitive of the default scene."""
    out = []
    for node, m in scene_instances(doc):
        if "mesh" in node:
            for prim in doc["meshes"][node["mesh"]].get("primitives", []):
                if prim.get("mode", 4) in (4, 5, 6) and "POSITION" in prim.get("attributes", {}):
                    out.append((m, prim))
    return out


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


def _world_attributes(prim: dict, m: np.ndarray, bufs: Buffers, doc: dict) -> dict[str, tuple[np.ndarray, bool]]:
    """Vertex attributes of one primitive, positions/normals/tangents in world space."""
    lin = m[:3, :3]
    flip = np.sign(np.linalg.det(lin)) or 1.0
    out = {}
    for name, acc_index in prim["attributes"].items():
        if name.startswith(_SKIN_PREFIXES):
            continue
        arr = bufs.accessor(acc_index)
        normalized = bool(doc["accessors"][acc_index].get("normalized", False))
        if name == "POSITION":
            arr = (arr.astype(np.float64) @ lin.T + m[:3, 3]).astype(np.float32)
        elif name == "NORMAL":
            arr = _unit(arr.astype(np.float64) @ np.linalg.inv(lin)).astype(np.float32)  # inverse transpose
        elif name == "TANGENT":
            xyz = _unit(arr[:, :3].astype(np.float64) @ lin.T)
            arr = np.column_stack([xyz, arr[:, 3] * flip]).astype(np.float32)
        out[name] = (arr, normalized)
    count = len(out["POSITION"][0])
    bad = [n for n, (a, _) in out.items() if len(a) != count]
    if bad:
        raise GLTFError(f"attribute(s) {', '.join(bad)} do not have one value per vertex")
    return out


def _image_bytes(image: dict, doc: dict, bufs: Buffers, base: Path) -> tuple[bytes, str]:
    if "bufferView" in image:
        view = doc["bufferViews"][image["bufferView"]]
        raw = bufs.buffer(view["buffer"])
        start = view.get("byteOffset", 0)
        return bytes(raw[start:start + view["byteLength"]]), image.get("mimeType", "image/png")
    uri = image.get("uri", "")
    if uri.startswith("data:"):
        head, _, payload = uri.partition(",")
        return base64.b64decode(payload), head[5:].split(";")[0] or "image/png"
    path = resolve_uri(base, uri, "image")
    return path.read_bytes(), image.get("mimeType") or mimetypes.guess_type(path.name)[0] or "image/png"


def gltf_parts_glb(path, abstraction: Abstraction) -> bytes:
    """Binary glTF of a glTF input split by face owner, keeping its materials and textures.

    Parameters
    ----------
    path : str or Path
        A ``.glb`` or ``.gltf`` file (the abstraction's input).
    abstraction : Abstraction

    Returns
    -------
    bytes
        A GLB with one node per primitive that owns at least one face; each node's mesh
        has one glTF primitive per input primitive it has faces of.

    Raises
    ------
    GLTFError
        The file is not a glTF this module can read (see :mod:`lightsq.io.gltf`).
    """
    path = Path(path)
    data = path.read_bytes()
    doc, binary = parse_glb(data) if data[:4] == b"glTF" else (parse_gltf_json(data), None)
    bufs = Buffers(doc, binary, path.parent)
    try:
        return _split(doc, bufs, path, abstraction)
    except GLTFError:
        raise
    except (KeyError, IndexError, TypeError, ValueError, struct.error) as err:
        raise GLTFError(f"malformed glTF ({err.__class__.__name__}: {err})") from None


def _split(doc: dict, bufs: Buffers, path: Path, abstraction: Abstraction) -> bytes:
    pieces = []  # (attributes, triangles, material) per input primitive instance
    for m, prim in _instances(doc):
        attrs = _world_attributes(prim, m, bufs, doc)
        n = len(attrs["POSITION"][0])
        idx = bufs.accessor(prim["indices"]).ravel().astype(np.int64) if "indices" in prim else np.arange(n)
        if idx.size and (idx.min() < 0 or idx.max() >= n):
            raise GLTFError("triangle index out of range")
        tri = triangles_of(idx, prim.get("mode", 4))
        if np.linalg.det(m[:3, :3]) < 0:  # a mirroring transform flips the winding
            tri = tri[:, ::-1]
        pieces.append((attrs, tri, prim.get("material")))
    all_v = [a["POSITION"][0].astype(np.float64) for a, _, _ in pieces]
    offsets = np.cumsum([0] + [len(v) for v in all_v])
    faces = (np.concatenate([t + o for (_, t, _), o in zip(pieces, offsets[:-1], strict=True)])
             if pieces else np.zeros((0, 3), dtype=np.int64))
    vertices = np.concatenate(all_v) if pieces else np.zeros((0, 3))
    centroids, area = _centroids_areas(vertices, faces)
    owner, phi = _owners(centroids, abstraction)
    errors = fit_errors(owner, phi, area, len(abstraction.primitives))
    face_start = np.cumsum([0] + [len(t) for _, t, _ in pieces])

    b, nodes, meshes = _Builder(), [], []
    for k in range(len(abstraction.primitives)):
        gl_prims, n_faces = [], 0
        for j, (attrs, tri, material) in enumerate(pieces):
            mine = tri[owner[face_start[j]:face_start[j + 1]] == k]
            if not len(mine):
                continue
            used, local = np.unique(mine, return_inverse=True)
            refs = {name: b.attribute(arr[used], normalized=norm, bounds=name == "POSITION")
                    for name, (arr, norm) in attrs.items()}
            gl = {"attributes": refs, "indices": b.indices(local.reshape(-1, 3)), "mode": 4}
            if material is not None:
                gl["material"] = material
            gl_prims.append(gl)
            n_faces += len(mine)
        if gl_prims:
            meshes.append({"name": f"sq_{abstraction.primitives[k].id}", "primitives": gl_prims})
            nodes.append(_part_node(abstraction, k, len(meshes) - 1, n_faces, errors[k]))

    out = _scene(abstraction, nodes, len(faces), path.name)
    if meshes:
        out["meshes"] = meshes
    # Materials, textures and samplers keep their indices; images move into the buffer.
    for key in ("materials", "textures", "samplers"):
        if doc.get(key):
            out[key] = copy.deepcopy(doc[key])
    images = []
    for image in doc.get("images", []):
        raw, mime = _image_bytes(image, doc, bufs, path.parent)
        images.append({"bufferView": b.view(raw), "mimeType": mime,
                       **({"name": image["name"]} if "name" in image else {})})
    if images:
        out["images"] = images
    for key in ("extensionsUsed", "extensionsRequired"):
        kept = [e for e in doc.get(key, []) if e not in _GEOMETRY_EXTENSIONS]
        if kept:
            out[key] = kept
    return b.glb(out)
