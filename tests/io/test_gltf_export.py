"""GLB export of abstractions and glTF loading with node transforms."""

from __future__ import annotations

import json
import struct

import numpy as np
import open3d as o3d
import pytest
from scipy.spatial.transform import Rotation

from lightsq.errors import InputError
from lightsq.geometry import superquadric
from lightsq.io import load_mesh, primitives_glb
from lightsq.primitives import Abstraction, Frame, Primitive


#: A turned frame (canonicalize's rotation): outputs must apply it.
FRAME_TURN = tuple(tuple(float(v) for v in row)
                   for row in Rotation.from_euler("xyz", [30, 45, 20], degrees=True).as_matrix())


def _abstraction(n=3) -> Abstraction:
    prims = tuple(
        Primitive.make(id=2 * i + 1, shape=(0.3 + 0.5 * i, 1.0), scale=(0.3, 0.2, 0.1 + 0.05 * i),
                       rotation=Rotation.from_rotvec([0.2 * i, 0.5, -0.1]).as_matrix(),
                       translation=(0.5 * i - 0.5, 0.1, 0.0), stage=("block", "regrow", "fill")[i % 3],
                       category=("main", "connector", "offcut")[i % 3])
        for i in range(n))
    return Abstraction(frame=Frame(center=(10.0, -3.0, 2.0), scale=2.5, rotation=FRAME_TURN), primitives=prims)


def _read_glb(data: bytes):
    """Independent minimal GLB reader for the tests: header, chunks, typed accessors."""
    magic, version, length = struct.unpack_from("<4sII", data)
    assert (magic, version, length) == (b"glTF", 2, len(data))
    jlen, jtype = struct.unpack_from("<I4s", data, 12)
    assert jtype == b"JSON" and jlen % 4 == 0
    doc = json.loads(data[20:20 + jlen])
    blen, btype = struct.unpack_from("<I4s", data, 20 + jlen)
    assert btype == b"BIN\x00" and blen % 4 == 0
    binary = data[28 + jlen:28 + jlen + blen]
    assert len(binary) == blen >= doc["buffers"][0]["byteLength"]

    def accessor(i):
        acc = doc["accessors"][i]
        view = doc["bufferViews"][acc["bufferView"]]
        dtype = {5126: "<f4", 5125: "<u4"}[acc["componentType"]]
        n = {"VEC3": 3, "SCALAR": 1}[acc["type"]]
        start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
        assert start % 4 == 0
        arr = np.frombuffer(binary, dtype=dtype, count=acc["count"] * n, offset=start)
        return arr.reshape(-1, n) if n > 1 else arr

    return doc, accessor


def test_glb_structure_positions_and_extras():
    ab = _abstraction()
    data = primitives_glb(ab, n_lat=12, n_lon=20)
    doc, accessor = _read_glb(data)
    assert doc["asset"]["version"] == "2.0"
    nodes = [doc["nodes"][i] for i in doc["scenes"][doc["scene"]]["nodes"]]
    assert [n["name"] for n in nodes] == ["sq_1_block", "sq_3_regrow", "sq_5_fill"]
    assert doc["scenes"][0]["extras"]["frame"] == {"center": [10.0, -3.0, 2.0], "scale": 2.5,
                                                   "rotation": [list(r) for r in FRAME_TURN]}
    colours = set()
    for node, prim in zip(nodes, ab.primitives):
        assert "matrix" not in node and "translation" not in node  # vertices are baked
        ex = node["extras"]
        assert ex == {"id": prim.id, "shape": list(prim.shape), "scale": list(prim.scale),
                      "rotation": [list(r) for r in prim.rotation], "translation": list(prim.translation),
                      "stage": prim.stage, "category": prim.category}
        back = Primitive.make(**ex)
        assert back == prim
        gp = doc["meshes"][node["mesh"]]["primitives"][0]
        pos = accessor(gp["attributes"]["POSITION"])
        nrm = accessor(gp["attributes"]["NORMAL"])
        idx = accessor(gp["indices"])
        v, f = superquadric.tessellate(*prim.params(), n_lat=12, n_lon=20)
        world = np.asarray(ab.frame.center) + ab.frame.scale * v @ np.asarray(FRAME_TURN).T  # input coordinates
        np.testing.assert_allclose(pos, world, atol=1e-5)
        np.testing.assert_array_equal(idx.reshape(-1, 3), f)
        np.testing.assert_allclose(np.linalg.norm(nrm, axis=1), 1.0, atol=1e-5)
        # Normals point outwards: away from the primitive's centre.
        centre = ab.frame.to_world(prim.t)
        assert (np.sum(nrm * (pos - centre), axis=1) > 0).mean() > 0.99
        acc = doc["accessors"][gp["attributes"]["POSITION"]]
        np.testing.assert_allclose(acc["min"], pos.min(axis=0))
        np.testing.assert_allclose(acc["max"], pos.max(axis=0))
        colour = doc["materials"][gp["material"]]["pbrMetallicRoughness"]["baseColorFactor"]
        colours.add(tuple(colour))
    assert len(colours) == 3


def test_glb_is_deterministic_and_readable_by_open3d(tmp_path):
    ab = _abstraction()
    data = primitives_glb(ab)
    assert data == primitives_glb(ab)
    path = tmp_path / "sq.glb"
    path.write_bytes(data)
    m = o3d.io.read_triangle_mesh(str(path))
    expected = np.vstack([ab.frame.to_world(superquadric.tessellate(*p.params())[0]) for p in ab.primitives])
    assert len(m.vertices) == len(expected)
    np.testing.assert_allclose(np.asarray(m.vertices).min(axis=0), expected.min(axis=0), atol=1e-5)
    np.testing.assert_allclose(np.asarray(m.vertices).max(axis=0), expected.max(axis=0), atol=1e-5)


def test_empty_abstraction_is_a_valid_glb():
    data = primitives_glb(Abstraction(Frame((0.0, 0.0, 0.0), 1.0), ()))
    magic, version, length = struct.unpack_from("<4sII", data)
    assert (magic, version, length) == (b"glTF", 2, len(data))
    doc = json.loads(data[20:])
    assert "nodes" not in doc["scenes"][0]


def test_load_mesh_merges_all_nodes(tmp_path):
    """Two primitives translated apart: the loaded mesh covers both."""
    sphere = dict(shape=(1.0, 1.0), scale=(0.5, 0.5, 0.5), rotation=np.eye(3))
    ab = Abstraction(Frame((0.0, 0.0, 0.0), 1.0), (
        Primitive.make(0, translation=(-3.0, 0.0, 0.0), **sphere),
        Primitive.make(1, translation=(4.0, 1.0, 0.0), **sphere)))
    path = tmp_path / "two.glb"
    path.write_bytes(primitives_glb(ab))
    mesh, notes = load_mesh(path)
    np.testing.assert_allclose(mesh.bounds, [[-3.5, -0.5, -0.5], [4.5, 1.5, 0.5]], atol=1e-5)
    assert "mesh has 2 connected components: treated as one shape" in notes


def _with_node_transforms(data: bytes) -> bytes:
    """Rewrite a 2-node GLB: node 0 rotated and translated, node 1 under a scaled,
    translated parent with a matrix transform of its own."""
    doc, accessor = _read_glb(data)
    jlen = struct.unpack_from("<I", data, 12)[0]
    binary = data[28 + jlen:]
    doc["nodes"][0]["rotation"] = [0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)]  # 90° about z
    doc["nodes"][0]["translation"] = [10.0, 0.0, 0.0]
    m = np.eye(4)
    m[:3, 3] = [0.0, 0.0, 1.0]
    doc["nodes"][1]["matrix"] = m.T.ravel().tolist()  # column-major
    doc["nodes"].append({"name": "parent", "children": [1], "scale": [2.0, 2.0, 2.0], "translation": [0.0, 5.0, 0.0]})
    doc["scenes"][0]["nodes"] = [0, 2]
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    body = struct.pack("<I4s", len(js), b"JSON") + js + struct.pack("<I4s", len(binary), b"BIN\x00") + binary
    return struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body


def test_load_mesh_applies_node_transforms(tmp_path):
    box = dict(shape=(0.1, 0.1), rotation=np.eye(3), translation=(0.0, 0.0, 0.0))
    ab = Abstraction(Frame((0.0, 0.0, 0.0), 1.0), (
        Primitive.make(0, scale=(1.0, 0.5, 0.25), **box), Primitive.make(1, scale=(0.5, 0.5, 0.5), **box)))
    path = tmp_path / "nodes.glb"
    path.write_bytes(_with_node_transforms(primitives_glb(ab, n_lat=8, n_lon=8)))
    mesh, _ = load_mesh(path)
    v0, _ = superquadric.tessellate(*ab.primitives[0].params(), n_lat=8, n_lon=8)
    v1, _ = superquadric.tessellate(*ab.primitives[1].params(), n_lat=8, n_lon=8)
    Rz = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    expected = np.vstack([v0 @ Rz.T + [10.0, 0.0, 0.0], 2.0 * (v1 + [0.0, 0.0, 1.0]) + [0.0, 5.0, 0.0]])
    np.testing.assert_allclose(mesh.bounds, [expected.min(axis=0), expected.max(axis=0)], atol=1e-5)
    # open3d (an independent reader) agrees on where the geometry is.
    ref = np.asarray(o3d.io.read_triangle_mesh(str(path)).vertices)
    np.testing.assert_allclose(mesh.bounds, [ref.min(axis=0), ref.max(axis=0)], atol=1e-5)


def test_gltf_with_required_compression_extension_is_rejected(tmp_path):
    doc, _ = _read_glb(primitives_glb(_abstraction(1)))
    doc["extensionsUsed"] = doc["extensionsRequired"] = ["KHR_draco_mesh_compression"]
    path = tmp_path / "draco.gltf"
    path.write_text(json.dumps(doc))
    with pytest.raises(InputError, match="KHR_draco_mesh_compression"):
        load_mesh(path)


def _tetra_gltf(tmp_path, uri_mode: str):
    """A tetrahedron as one TRIANGLE_STRIP, in a .gltf with an embedded or external buffer."""
    import base64

    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype="<f4")
    idx = np.array([0, 1, 2, 3, 0, 1], dtype="<u2")
    blob = pos.tobytes() + idx.tobytes()
    if uri_mode == "data":
        uri = "data:application/octet-stream;base64," + base64.b64encode(blob).decode()
    else:
        (tmp_path / "tetra.bin").write_bytes(blob)
        uri = "tetra.bin"
    doc = {
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "translation": [0.0, 0.0, 2.0]}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "mode": 5}]}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
             "min": [0, 0, 0], "max": [1, 1, 1]},
            {"bufferView": 1, "componentType": 5123, "count": 6, "type": "SCALAR"}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 48},
                        {"buffer": 0, "byteOffset": 48, "byteLength": 12}],
        "buffers": [{"byteLength": len(blob), "uri": uri}],
    }
    path = tmp_path / f"tetra_{uri_mode}.gltf"
    path.write_text(json.dumps(doc))
    return path


@pytest.mark.parametrize("uri_mode", ["data", "file"])
def test_gltf_text_with_triangle_strip(tmp_path, uri_mode):
    mesh, notes = load_mesh(_tetra_gltf(tmp_path, uri_mode))
    assert notes == []  # closed, one component, nothing to repair
    assert mesh.faces.shape == (4, 3)
    np.testing.assert_allclose(mesh.bounds, [[0, 0, 2], [1, 1, 3]])
    # Strip winding alternates: decoded right, all faces agree and enclose the volume.
    v = mesh.vertices[mesh.faces]
    signed = np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2])).sum() / 6
    assert abs(signed) == pytest.approx(1 / 6)
