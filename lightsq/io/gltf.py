"""glTF 2.0: a GLB writer for abstractions and a small triangle reader for input meshes.

Both use only numpy, json and struct.

Writer
------
:func:`primitives_glb` writes one mesh and one node per primitive, named
``sq_<id>_<stage>``, each with its own PBR material. Vertices are baked in the *input
mesh's* coordinates (``world = center + scale * R_f p``,
``R_f`` the frame's rotation) and every node has the identity
transform, so the file overlays the input even in viewers that ignore node transforms.
Each node's ``extras`` hold the primitive's parameters in the normalized frame; the
scene's ``extras`` hold the frame.

Reader
------
:func:`read_gltf_triangles` merges every triangle primitive of the default scene into one
triangle soup with the node transforms applied (``matrix`` or ``T * R * S``, composed
down the node hierarchy). open3d 0.20 ignores node transforms when it reads glTF, which is
why the loader does not use it for these files.

The reader works on hostile files in bounded time and memory: accessors must lie inside
their buffers; the scene walk (:func:`scene_instances`) expands at most
:data:`MAX_INSTANCES` node instances and :data:`MAX_INSTANCE_DEPTH` levels (a node listing
the same child twice, 60 levels deep, would otherwise mean 2⁶⁰ instances) and gathers at
most :data:`MAX_VERTICES` vertices; external
buffers and images (:func:`resolve_uri`) are read only from the file's own folder, with
their URIs percent-decoded, or from ``data:`` URIs.
"""

from __future__ import annotations

import base64
import colorsys
import json
import struct
from pathlib import Path
from urllib.parse import unquote, urlsplit

import numpy as np

from lightsq.geometry import superquadric
from lightsq.primitives import Abstraction

_GLB_MAGIC = 0x46546C67  # b"glTF"
_CHUNK_JSON = 0x4E4F534A
_CHUNK_BIN = 0x004E4942
_FLOAT, _UINT = 5126, 5125
_ARRAY_BUFFER, _ELEMENT_ARRAY_BUFFER = 34962, 34963
#: Most node instances one scene walk expands (instancing a mesh more often than this is
#: taken for a node-graph bomb).
MAX_INSTANCES = 10_000
#: Most vertices the reader gathers from all instances together.
MAX_VERTICES = 5_000_000
#: Deepest node hierarchy the scene walk follows.
MAX_INSTANCE_DEPTH = 64
#: Golden-ratio hue step: consecutive primitives get well separated colours.
_GOLDEN = 0.618033988749895


class GLTFError(ValueError):
    """The file is not a glTF we can read; the message is one line for the user."""


# --------------------------------------------------------------------------- writer


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted vertex normals ``(v, 3)``; well defined at the poles too."""
    fn = np.cross(vertices[faces[:, 1]] - vertices[faces[:, 0]], vertices[faces[:, 2]] - vertices[faces[:, 0]])
    # Corner by corner, face by face: the order np.add.at over the three columns sums in.
    corners = faces.T.ravel()
    weights = np.tile(fn, (3, 1))
    vn = np.stack([np.bincount(corners, weights[:, k], len(vertices)) for k in range(3)], axis=1)
    vn = vn.astype(vertices.dtype, copy=False)
    length = np.linalg.norm(vn, axis=1)
    flat = length <= 1e-300
    if flat.any():
        # glTF requires unit normals: fall back to the direction from the centroid.
        vn[flat] = vertices[flat] - vertices.mean(axis=0)
        length[flat] = np.linalg.norm(vn[flat], axis=1)
        vn[flat & (length <= 1e-300)] = (0.0, 0.0, 1.0)
        length[flat & (length <= 1e-300)] = 1.0
    return vn / length[:, None]


def primitive_colour(i: int) -> list[float]:
    """Linear RGBA of primitive ``i``: golden-ratio hues, the same in every output."""
    r, g, b = colorsys.hsv_to_rgb((0.11 + i * _GOLDEN) % 1.0, 0.65, 0.95)
    return [round(r, 6), round(g, 6), round(b, 6), 1.0]


def primitives_glb(abstraction: Abstraction, n_lat: int = 24, n_lon: int = 48) -> bytes:
    """Binary glTF 2.0 of the abstraction's tessellated primitives.

    Parameters
    ----------
    abstraction : Abstraction
        Primitives in the normalized frame and the frame mapping them to the input.
    n_lat, n_lon : int
        Tessellation resolution passed to :func:`superquadric.tessellate`.

    Returns
    -------
    bytes
        A GLB with one node, mesh and material per primitive (in input coordinates).
    """
    frame = abstraction.frame
    blob = bytearray()
    views, accessors, meshes, nodes, materials = [], [], [], [], []

    def add_view(data: bytes, target: int) -> int:
        views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(data), "target": target})
        blob.extend(data)
        blob.extend(b"\x00" * (-len(blob) % 4))  # keep every view 4-byte aligned
        return len(views) - 1

    for i, prim in enumerate(abstraction.primitives):
        v, f = superquadric.tessellate(*prim.params(), n_lat=n_lat, n_lon=n_lon)
        v = frame.to_world(v)
        n = vertex_normals(v, f)
        pos32 = v.astype(np.float32)
        acc = len(accessors)
        accessors.append({
            "bufferView": add_view(pos32.tobytes(), _ARRAY_BUFFER), "componentType": _FLOAT,
            "count": len(pos32), "type": "VEC3",
            "min": [float(x) for x in pos32.min(axis=0)], "max": [float(x) for x in pos32.max(axis=0)],
        })
        accessors.append({"bufferView": add_view(n.astype(np.float32).tobytes(), _ARRAY_BUFFER),
                          "componentType": _FLOAT, "count": len(n), "type": "VEC3"})
        accessors.append({"bufferView": add_view(f.astype(np.uint32).tobytes(), _ELEMENT_ARRAY_BUFFER),
                          "componentType": _UINT, "count": int(f.size), "type": "SCALAR"})
        materials.append({"name": f"sq_{prim.id}", "doubleSided": False, "pbrMetallicRoughness": {
            "baseColorFactor": primitive_colour(i), "metallicFactor": 0.0, "roughnessFactor": 0.8}})
        meshes.append({"name": f"sq_{prim.id}", "primitives": [{
            "attributes": {"POSITION": acc, "NORMAL": acc + 1}, "indices": acc + 2,
            "material": i, "mode": 4}]})
        nodes.append({"name": f"sq_{prim.id}_{prim.stage}", "mesh": i, "extras": {
            "id": prim.id, "shape": list(prim.shape), "scale": list(prim.scale),
            "rotation": [list(r) for r in prim.rotation], "translation": list(prim.translation),
            "stage": prim.stage, "category": prim.category}})

    doc = {
        "asset": {"version": "2.0", "generator": "lightsq"},
        "scene": 0,
        "scenes": [{"name": "lightsq", "nodes": list(range(len(nodes))),
                    "extras": {"frame": frame.record()}}],
        "nodes": nodes, "meshes": meshes, "materials": materials,
        "accessors": accessors, "bufferViews": views,
    }
    if blob:
        doc["buffers"] = [{"byteLength": len(blob)}]
    else:  # no primitives: a valid, empty scene (the spec forbids empty arrays)
        for key in ("nodes", "meshes", "materials", "accessors", "bufferViews"):
            del doc[key]
        del doc["scenes"][0]["nodes"]
    js = json.dumps(doc, separators=(",", ":"), allow_nan=False).encode("utf-8")
    js += b" " * (-len(js) % 4)
    out = bytearray(struct.pack("<III", _GLB_MAGIC, 2, 0))
    out += struct.pack("<II", len(js), _CHUNK_JSON) + js
    if blob:
        out += struct.pack("<II", len(blob), _CHUNK_BIN) + bytes(blob)
    struct.pack_into("<I", out, 8, len(out))
    return bytes(out)


# --------------------------------------------------------------------------- reader

_NP_TYPES = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}
_N_COMP = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


def parse_glb(data: bytes) -> tuple[dict, bytes | None]:
    """Split a GLB into its JSON document and BIN chunk (``None`` when absent)."""
    if len(data) < 20:
        raise GLTFError("file too short to be a GLB")
    magic, version, _ = struct.unpack_from("<III", data, 0)
    if magic != _GLB_MAGIC:
        raise GLTFError("not a binary glTF (bad magic number)")
    if version != 2:
        raise GLTFError(f"glTF version {version} is not supported (need 2)")
    length, kind = struct.unpack_from("<II", data, 12)
    if kind != _CHUNK_JSON or 20 + length > len(data):
        raise GLTFError("GLB has no valid JSON chunk")
    doc = parse_gltf_json(data[20:20 + length])
    off = 20 + length + (-length % 4)
    binary = None
    if off + 8 <= len(data):
        blen, bkind = struct.unpack_from("<II", data, off)
        if bkind == _CHUNK_BIN:
            binary = data[off + 8:off + 8 + blen]
    return doc, binary


def parse_gltf_json(raw: bytes) -> dict:
    """A .gltf file's JSON document, checked to be one (:class:`GLTFError` otherwise)."""
    try:
        doc = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise GLTFError(f"invalid glTF JSON ({err.__class__.__name__})") from None
    if not isinstance(doc, dict) or "asset" not in doc:
        raise GLTFError("not a glTF document (no 'asset')")
    return doc


def _node_matrix(node: dict) -> np.ndarray:
    """Local 4x4 transform of a node (glTF stores ``matrix`` column-major)."""
    if "matrix" in node:
        return np.asarray(node["matrix"], dtype=np.float64).reshape(4, 4).T
    x, y, z, w = node.get("rotation", (0.0, 0.0, 0.0, 1.0))
    rot = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
    m = np.eye(4)
    m[:3, :3] = rot * np.asarray(node.get("scale", (1.0, 1.0, 1.0)), dtype=np.float64)
    m[:3, 3] = node.get("translation", (0.0, 0.0, 0.0))
    return m


class Buffers:
    """A glTF document's buffers (the GLB's binary chunk, data URIs, files beside it),
    each read once, and its accessors decoded from them."""

    def __init__(self, doc: dict, binary: bytes | None, base: Path):
        self.doc, self.binary, self.base, self.cache = doc, binary, base, {}

    def buffer(self, i: int) -> bytes:
        if i not in self.cache:
            uri = self.doc["buffers"][i].get("uri")
            if uri is None:
                if self.binary is None:
                    raise GLTFError("buffer without data (no BIN chunk)")
                self.cache[i] = self.binary
            elif uri.startswith("data:"):
                self.cache[i] = base64.b64decode(uri.split(",", 1)[1])
            else:
                self.cache[i] = resolve_uri(self.base, uri, "buffer").read_bytes()
        return self.cache[i]

    def accessor(self, i: int) -> np.ndarray:
        acc = self.doc["accessors"][i]
        if "sparse" in acc or "bufferView" not in acc:
            raise GLTFError("sparse or buffer-less accessors are not supported")
        dtype = np.dtype(_NP_TYPES[acc["componentType"]]).newbyteorder("<")
        ncomp, count = _N_COMP[acc["type"]], int(acc["count"])
        view = self.doc["bufferViews"][acc["bufferView"]]
        raw = self.buffer(view["buffer"])
        start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
        stride = view.get("byteStride") or dtype.itemsize * ncomp
        if count == 0:
            return np.zeros((0, ncomp), dtype=dtype)
        if start + stride * (count - 1) + dtype.itemsize * ncomp > len(raw):
            raise GLTFError(f"accessor {i} runs past the end of its buffer")
        out = np.ndarray((count, ncomp), dtype=dtype, buffer=raw, offset=start, strides=(stride, dtype.itemsize))
        return np.array(out)


def resolve_uri(base: Path, uri: str, what: str) -> Path:
    """The file a relative glTF ``uri`` names inside folder ``base``.

    The URI is percent-decoded (``my%20box.bin`` names ``my box.bin``). Absolute paths,
    other schemes, ``..`` and symbolic links leading out of ``base`` are refused: a glTF
    file may only read beside itself.

    Raises
    ------
    GLTFError
        The URI leaves ``base`` or names no file.
    """
    parts = urlsplit(uri)
    path = unquote(parts.path)
    if parts.scheme or parts.netloc or path.startswith(("/", "\\")) or "\x00" in path:
        raise GLTFError(f"external {what} '{uri}' is not a relative path beside the file; refused")
    base = Path(base).resolve()
    target = (base / path).resolve()
    if not target.is_relative_to(base):
        raise GLTFError(f"external {what} '{uri}' lies outside the file's folder; refused")
    if not target.is_file():
        raise GLTFError(f"external {what} '{uri}' not found")
    return target


def scene_instances(doc: dict, document_order: bool = True):
    """Yield ``(node, world matrix)`` for every node instance of the default scene.

    Depth first; ``document_order=False`` visits the last root and the last child first.

    Raises
    ------
    GLTFError
        More than :data:`MAX_INSTANCES` instances or :data:`MAX_INSTANCE_DEPTH` levels.
    """
    nodes = doc.get("nodes", [])
    scenes = doc.get("scenes", [])
    if scenes:
        roots = scenes[doc.get("scene", 0)].get("nodes", [])
    else:  # no scene: every node that is nobody's child is a root
        children = {c for n in nodes for c in n.get("children", [])}
        roots = [i for i in range(len(nodes)) if i not in children]
    order = reversed if document_order else list
    stack = [(r, np.eye(4), 0) for r in order(roots)]
    count = 0
    while stack:
        ni, parent, depth = stack.pop()
        if depth > MAX_INSTANCE_DEPTH:
            raise GLTFError("node hierarchy is too deep or cyclic")
        count += 1
        if count > MAX_INSTANCES:
            raise GLTFError(f"the scene expands to more than {MAX_INSTANCES} node instances "
                            "(nodes listing the same children repeatedly); refused")
        node = nodes[ni]
        m = parent @ _node_matrix(node)
        stack.extend((c, m, depth + 1) for c in order(node.get("children", [])))
        yield node, m


def triangles_of(indices: np.ndarray, mode: int) -> np.ndarray:
    """Faces ``(m, 3)`` from TRIANGLES (4), TRIANGLE_STRIP (5) or TRIANGLE_FAN (6) indices."""
    if mode == 4:
        return indices[: len(indices) // 3 * 3].reshape(-1, 3)
    if mode == 5:
        k = np.arange(len(indices) - 2)
        odd = (k % 2).astype(bool)  # odd strip triangles swap two vertices to keep orientation
        a, b = indices[k], indices[k + 1]
        return np.stack([np.where(odd, b, a), np.where(odd, a, b), indices[k + 2]], 1)
    if mode == 6:
        k = np.arange(1, len(indices) - 1)
        return np.stack([np.full(len(k), indices[0]), indices[k], indices[k + 1]], 1)
    return np.zeros((0, 3), dtype=np.int64)


def read_gltf_triangles(path) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """All triangles of a .glb/.gltf's default scene, node transforms applied.

    Returns
    -------
    vertices : (n, 3) float64
    faces : (m, 3) int64
    notes : list of str
        What was skipped (points and lines primitives).

    Raises
    ------
    GLTFError
        Not a glTF, malformed, or needs an unsupported extension (e.g. Draco).
    """
    path = Path(path)
    data = path.read_bytes()
    if data[:4] == b"glTF":
        doc, binary = parse_glb(data)
    else:
        doc, binary = parse_gltf_json(data), None
    try:
        return _collect(doc, Buffers(doc, binary, path.parent))
    except GLTFError:
        raise
    except (KeyError, IndexError, TypeError, ValueError, AttributeError, struct.error) as err:
        raise GLTFError(f"malformed glTF ({err.__class__.__name__}: {err})") from None


def _collect(doc: dict, bufs: Buffers) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Walk the default scene and gather its triangles in scene coordinates."""
    # Geometry extensions (Draco, meshopt, quantization) change how buffers decode.
    required = set(doc.get("extensionsRequired", [])) - {"KHR_materials_unlit", "KHR_texture_transform"}
    if required:
        raise GLTFError(f"needs unsupported glTF extension(s): {', '.join(sorted(required))}")
    verts, faces, notes, skipped = [], [], [], 0
    n_verts = 0
    for node, m in scene_instances(doc, document_order=False):
        if "mesh" not in node:
            continue
        for prim in doc["meshes"][node["mesh"]].get("primitives", []):
            mode = prim.get("mode", 4)
            if mode not in (4, 5, 6) or "POSITION" not in prim.get("attributes", {}):
                skipped += 1
                continue
            pos = bufs.accessor(prim["attributes"]["POSITION"]).astype(np.float64)
            if n_verts + len(pos) > MAX_VERTICES:
                raise GLTFError(f"the scene has more than {MAX_VERTICES} vertices in all its "
                                "instances; refused")
            idx = (bufs.accessor(prim["indices"]).ravel().astype(np.int64)
                   if "indices" in prim else np.arange(len(pos), dtype=np.int64))
            if idx.size and (idx.min() < 0 or idx.max() >= len(pos)):
                raise GLTFError("triangle index out of range")
            tri = triangles_of(idx, mode)
            if np.linalg.det(m[:3, :3]) < 0:  # a mirroring transform flips the winding
                tri = tri[:, ::-1]
            verts.append(pos @ m[:3, :3].T + m[:3, 3])
            faces.append(tri + n_verts)
            n_verts += len(pos)
    if skipped:
        notes.append(f"skipped {skipped} glTF primitive(s) that are not triangles")
    if not verts:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64), notes
    return np.concatenate(verts), np.concatenate(faces).astype(np.int64), notes
