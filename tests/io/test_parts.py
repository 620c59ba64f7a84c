"""parts.glb: the input split by owning primitive, geometry-only and from textured glTF."""

from __future__ import annotations

import json
import struct
import zlib

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from lightsq import shapes
from lightsq.io import Mesh
from lightsq.io.mesh import SourceFile
from lightsq.io.gltf import read_gltf_triangles
from lightsq.io.parts import face_owners, gltf_parts_glb, parts_glb
from lightsq.primitives import Abstraction, Frame, Primitive
from lightsq.stages.export import Export

FRAME = Frame(center=(1.0, -2.0, 0.5), scale=2.0)


def _snowman():
    """The snowman in world coordinates, and its four parts as primitives (normalized)."""
    parts = shapes.snowman()
    v, f = shapes.union_mesh(parts, resolution=40)
    prims = tuple(Primitive.make(i, *p) for i, p in enumerate(parts))
    return FRAME.to_world(v), f, Abstraction(FRAME, prims)


# --------------------------------------------------------------------------- a GLB reader


def _read(data: bytes):
    """Independent GLB reader: JSON, and accessors as arrays (strides, normalized ints)."""
    magic, version, length = struct.unpack_from("<4sII", data)
    assert (magic, version, length) == (b"glTF", 2, len(data))
    jlen, _ = struct.unpack_from("<I4s", data, 12)
    doc = json.loads(data[20:20 + jlen])
    binary = data[28 + jlen:] if len(data) > 20 + jlen else b""
    dtypes = {5120: "i1", 5121: "u1", 5122: "i2", 5123: "u2", 5125: "u4", 5126: "f4"}
    ncomp = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}

    def accessor(i):
        acc = doc["accessors"][i]
        view = doc["bufferViews"][acc["bufferView"]]
        dt = np.dtype("<" + dtypes[acc["componentType"]])
        n = ncomp[acc["type"]]
        stride = view.get("byteStride", dt.itemsize * n)
        assert stride % 4 == 0 or acc["type"] == "SCALAR"
        start = view["byteOffset"] + acc.get("byteOffset", 0)
        arr = np.ndarray((acc["count"], n), dt, binary, start, (stride, dt.itemsize)).copy()
        if acc.get("normalized"):
            arr = arr.astype(np.float64) / np.iinfo(dt).max
        return arr

    return doc, accessor, binary


def _triangles_of(doc, accessor):
    """Per node: (faces (m, 3, 3) world positions, [per glTF primitive dicts of arrays])."""
    out = {}
    for i in doc["scenes"][0].get("nodes", []):
        node = doc["nodes"][i]
        tris, prims = [], []
        for gp in doc["meshes"][node["mesh"]]["primitives"]:
            idx = accessor(gp["indices"]).reshape(-1, 3)
            attrs = {k: accessor(a) for k, a in gp["attributes"].items()}
            assert idx.max() < len(attrs["POSITION"]) and len(np.unique(idx)) == len(attrs["POSITION"])
            tris.append(attrs["POSITION"][idx])
            prims.append({"indices": idx, "material": gp.get("material"), **attrs})
        out[node["name"]] = (np.concatenate(tris), prims, node["extras"])
    return out


def _tri_keys(tris: np.ndarray) -> list:
    """Order-free keys of triangles (their corners rounded, sorted)."""
    r = np.round(tris.astype(np.float64), 4)
    return sorted(tuple(sorted(map(tuple, t))) for t in r)


# --------------------------------------------------------------------------- geometry only


def test_every_face_is_owned_exactly_once_and_nodes_are_named_like_primitives():
    v, f, ab = _snowman()
    doc, accessor, _ = _read(parts_glb(v, f, ab))
    nodes = _triangles_of(doc, accessor)
    assert list(nodes) == ["sq_0_fill", "sq_1_fill", "sq_2_fill", "sq_3_fill"]
    assert sum(len(t) for t, _, _ in nodes.values()) == len(f)
    assert sum(e["faces"] for _, _, e in nodes.values()) == len(f) == doc["scenes"][0]["extras"]["faces"]
    got = _tri_keys(np.concatenate([t for t, _, _ in nodes.values()]))
    assert got == _tri_keys(v[f].astype(np.float32))  # the same faces, each once
    for name, (_, prims, extras) in nodes.items():
        assert extras["primitive_id"] == int(name.split("_")[1]) and extras["fit_error"] < 0.05
        assert "NORMAL" in prims[0]


def test_faces_go_to_the_part_they_lie_on():
    v, f, ab = _snowman()
    owner, phi = face_owners(v, f, ab)
    z = FRAME.to_normalized(v[f].mean(axis=1))[:, 2]
    assert (owner[z < -0.6] == 0).all()          # bottom of the lower sphere
    assert (owner[z > 1.1] == 3).all()           # top of the hat
    assert (owner[(z > 0.35) & (z < 0.45)] == 1).all()  # the middle sphere's waist
    assert np.abs(phi).max() < 0.1 * FRAME.scale  # the surface lies on the parts


def test_ownership_is_the_smallest_radial_sdf_first_on_ties(monkeypatch):
    """Against every primitive's SDF at every centroid, in blocks smaller than the input."""
    from lightsq.geometry import superquadric
    from lightsq.io import parts

    rng = np.random.default_rng(3)
    prims = [Primitive.make(i, rng.uniform(0.2, 1.8, 2), rng.uniform(0.05, 0.4, 3),
                            Rotation.random(random_state=i).as_matrix(), rng.uniform(-0.8, 0.8, 3))
             for i in range(12)]
    prims.append(Primitive.make(12, *prims[5].params()[:2], prims[5].rotation, prims[5].translation))  # a twin
    ab = Abstraction(FRAME, tuple(prims))
    v = FRAME.to_world(rng.uniform(-1.2, 1.2, (3000, 3)))
    f = np.arange(3000).reshape(-1, 3)
    monkeypatch.setattr(parts, "_CHUNK", 128)
    owner, phi = face_owners(v, f, ab)
    p = FRAME.to_normalized(v[f].mean(axis=1))
    every = np.stack([superquadric.radial_sdf(p, *q.params()) for q in prims], axis=1)
    assert np.array_equal(owner, np.argmin(every, axis=1))
    np.testing.assert_allclose(phi, every.min(axis=1) * FRAME.scale, rtol=1e-12)
    assert not (owner == 12).any() and (owner == 5).any()  # the twin loses every tie


def test_a_primitive_that_owns_no_face_has_no_node():
    v, f, ab = _snowman()
    far = Primitive.make(9, (1, 1), (0.1, 0.1, 0.1), np.eye(3), (0, 0, 8.0))
    inner = Primitive.make(7, (1, 1), (0.01, 0.01, 0.01), np.eye(3), (0, 0, -0.45))  # deep inside
    ab = Abstraction(FRAME, ab.primitives + (far, inner))
    doc, accessor, _ = _read(parts_glb(v, f, ab))
    assert len(doc["nodes"]) == 4 < len(ab.primitives)
    assert sum(len(t) for t, _, _ in _triangles_of(doc, accessor).values()) == len(f)


def test_no_primitives_gives_an_empty_valid_scene():
    v, f, _ = _snowman()
    doc, _, _ = _read(parts_glb(v, f, Abstraction(FRAME, ())))
    assert "nodes" not in doc and doc["scenes"][0]["extras"]["faces"] == len(f)


def test_export_stage_writes_parts_and_usd():
    v, f, ab = _snowman()
    files = Export(n_lat=8, n_lon=12)(primitives=ab.primitives, frame=ab.frame,
                                      mesh=Mesh(vertices=v, faces=f),
                                      source=SourceFile())["files"]
    assert sorted(files) == ["parts.glb", "primitives.glb", "primitives.json", "primitives.usda"]
    assert files["parts.glb"][:4] == b"glTF" and files["primitives.usda"].startswith(b"#usda 1.0")


# --------------------------------------------------------------------------- textured glTF


def _png(w=4, h=4) -> bytes:
    rows = b"".join(b"\x00" + bytes(c for x in range(w) for c in (x * 60, y * 60, 128)) for y in range(h))

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(rows)) + chunk(b"IEND", b""))


def _textured(tmp_path, external: bool):
    """A glTF of the dumbbell in two meshes under two transformed nodes.

    Mesh 0 (node 0, a TRS transform): float UVs, a textured material. Mesh 1 (node 1, a
    child with a mirroring matrix): normalized uint8 UVs and uint8 colours, a plain
    material. Returns the path, the world triangles with their UVs, and the image bytes.
    """
    v, f = shapes.union_mesh(shapes.dumbbell(), resolution=28)
    left = v[f].mean(axis=1)[:, 0] < 0
    blob, views, accessors = bytearray(), [], []

    def add(arr, kind, ctype, normalized=False, target=34962):
        views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": arr.nbytes, "target": target})
        if kind == "VEC2" and arr.dtype == np.uint8:
            views[-1]["byteStride"] = 4  # glTF: vertex elements 4-byte aligned
            padded = np.zeros((len(arr), 4), np.uint8)
            padded[:, :2] = arr
            views[-1]["byteLength"] = padded.nbytes
            blob.extend(padded.tobytes())
        else:
            blob.extend(arr.tobytes())
        blob.extend(b"\0" * (-len(blob) % 4))
        acc = {"bufferView": len(views) - 1, "componentType": ctype, "count": len(arr), "type": kind}
        if normalized:
            acc["normalized"] = True
        if kind == "VEC3" and ctype == 5126:
            acc["min"], acc["max"] = arr.min(0).tolist(), arr.max(0).tolist()
        accessors.append(acc)
        return len(accessors) - 1

    meshes, world = [], []
    rot = Rotation.from_euler("xyz", [0.3, -0.5, 0.9])
    m0 = np.eye(4)
    m0[:3, :3] = rot.as_matrix() * 1.5
    m0[:3, 3] = (0.2, -0.4, 1.0)
    m1_local = np.diag([-1.0, 1.0, 1.0, 1.0])
    m1_local[:3, 3] = (0.0, 0.3, 0.0)
    for k, (sel, m) in enumerate(((left, m0), (~left, m0 @ m1_local))):
        faces = f[sel]
        used, local = np.unique(faces, return_inverse=True)
        pos = v[used].astype(np.float32)
        uv = (pos[:, :2] - pos[:, :2].min(0)) / np.ptp(pos[:, :2], axis=0)
        attrs = {"POSITION": add(pos, "VEC3", 5126)}
        if k == 0:
            attrs["TEXCOORD_0"] = add(uv.astype(np.float32), "VEC2", 5126)
        else:
            uv = np.round(uv * 255).astype(np.uint8)
            attrs["TEXCOORD_0"] = add(uv, "VEC2", 5121, normalized=True)
            attrs["COLOR_0"] = add(np.full((len(pos), 4), (200, 30, 30, 255), np.uint8), "VEC4", 5121, True)
            uv = uv / 255.0
        idx = add(local.reshape(-1, 3).astype(np.uint32).ravel(), "SCALAR", 5125, target=34963)
        meshes.append({"primitives": [{"attributes": attrs, "indices": idx, "material": k}]})
        tri = local.reshape(-1, 3)
        if k == 1:
            tri = tri[:, ::-1]  # the mirror flips the winding, as any reader does
        w = pos.astype(np.float64) @ m[:3, :3].T + m[:3, 3]
        world.append(np.concatenate([w[tri], uv[tri]], axis=2))
    png = _png()
    doc = {
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "translation": m0[:3, 3].tolist(), "rotation": rot.as_quat().tolist(),
                   "scale": [1.5, 1.5, 1.5], "children": [1]},
                  {"mesh": 1, "matrix": m1_local.T.ravel().tolist()}],
        "meshes": meshes,
        "materials": [{"name": "painted", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}},
                      {"name": "red", "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.1, 0.1, 1.0]}}],
        "textures": [{"sampler": 0, "source": 0}], "samplers": [{"magFilter": 9729}],
        "accessors": accessors, "bufferViews": views,
    }
    if external:
        (tmp_path / "skin tex.png").write_bytes(png)
        (tmp_path / "mesh.bin").write_bytes(bytes(blob))
        doc["images"] = [{"uri": "skin%20tex.png", "name": "skin"}]
        doc["buffers"] = [{"byteLength": len(blob), "uri": "mesh.bin"}]
        path = tmp_path / "textured.gltf"
        path.write_text(json.dumps(doc))
    else:
        views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(png)})
        blob.extend(png)
        blob.extend(b"\0" * (-len(blob) % 4))
        doc["images"] = [{"bufferView": len(views) - 1, "mimeType": "image/png", "name": "skin"}]
        doc["buffers"] = [{"byteLength": len(blob)}]
        js = json.dumps(doc).encode()
        js += b" " * (-len(js) % 4)
        data = (struct.pack("<III", 0x46546C67, 2, 28 + len(js) + len(blob)) + struct.pack("<II", len(js), 0x4E4F534A)
                + js + struct.pack("<II", len(blob), 0x004E4942) + bytes(blob))
        path = tmp_path / "textured.glb"
        path.write_bytes(data)
    return path, np.concatenate(world), png


@pytest.mark.parametrize("external", [False, True], ids=["glb", "gltf+external-image"])
def test_textured_gltf_keeps_materials_uvs_and_textures(tmp_path, external):
    path, world, png = _textured(tmp_path, external)
    v, f, _ = read_gltf_triangles(path)
    assert len(f) == len(world)
    rot = Rotation.from_euler("xyz", [0.3, -0.5, 0.9])  # node 0's transform carries the parts
    ab = Abstraction(Frame((0.0, 0.0, 0.0), 1.0), tuple(
        Primitive.make(i, s, 1.5 * sc, rot.as_matrix() @ R, (0.2, -0.4, 1.0) + 1.5 * rot.apply(t))
        for i, (s, sc, R, t) in enumerate(shapes.dumbbell())))
    out = gltf_parts_glb(path, ab)
    doc, accessor, binary = _read(out)
    # Materials, textures and samplers as they were; the image carried inside the GLB.
    assert [m["name"] for m in doc["materials"]] == ["painted", "red"]
    assert doc["textures"] == [{"sampler": 0, "source": 0}] and doc["samplers"] == [{"magFilter": 9729}]
    image = doc["images"][0]
    view = doc["bufferViews"][image["bufferView"]]
    assert image["mimeType"] == "image/png" and image["name"] == "skin"
    assert binary[view["byteOffset"]:view["byteOffset"] + view["byteLength"]] == png
    # Every input face once, with its UVs, in world coordinates; ownership as computed on
    # the merged geometry.
    nodes = _triangles_of(doc, accessor)
    owner, _ = face_owners(v, f, ab)
    assert {n: e["faces"] for n, (_, _, e) in nodes.items()} == {
        f"sq_{k}_fill": int((owner == k).sum()) for k in range(3) if (owner == k).any()}
    got = []
    for _, prims, _ in nodes.values():
        for gp in prims:
            assert "TEXCOORD_0" in gp and gp["material"] in (0, 1)
            assert ("COLOR_0" in gp) == (gp["material"] == 1)
            corners = np.concatenate([gp["POSITION"], gp["TEXCOORD_0"]], axis=1)
            got.append(corners[gp["indices"]])
    assert _tri_keys(np.concatenate(got)) == _tri_keys(world)
    assert len(read_gltf_triangles(_write(tmp_path, out))[1]) == len(f)  # lightsq reads it back


def _write(tmp_path, data):
    p = tmp_path / "parts.glb"
    p.write_bytes(data)
    return p
