"""load_mesh: formats, bad input, repairs, topology warnings, real files."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import open3d as o3d
import pytest

from lightsq.errors import InputError
from lightsq.io import Mesh, load_mesh, mesh_file_hash

DATA = Path(__file__).parents[2] / ".." / "shared" / "data"


def _box(lo=(0.0, 0.0, 0.0), size=(2.0, 1.0, 0.5)) -> o3d.geometry.TriangleMesh:
    m = o3d.geometry.TriangleMesh.create_box(*size)
    m.translate(lo)
    return m


def _write_obj(path: Path, v, f) -> Path:
    lines = [f"v {x!r} {y!r} {z!r}" for x, y, z in np.asarray(v, dtype=float).tolist()]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in np.asarray(f)]
    path.write_text("\n".join(lines) + "\n")
    return path


def _cube_soup():
    """A unit cube whose 12 triangles each have their own 3 vertices (36 vertices)."""
    m = o3d.geometry.TriangleMesh.create_box()
    v, f = np.asarray(m.vertices), np.asarray(m.triangles)
    return v[f].reshape(-1, 3), np.arange(36).reshape(-1, 3)


@pytest.mark.parametrize("ext", [".ply", ".obj", ".off", ".stl", ".glb"])
@pytest.mark.parametrize("shape", ["box", "sphere"])
def test_round_trip_every_format(tmp_path, ext, shape):
    if shape == "box":
        m, lo, hi = _box((1.0, -2.0, 3.0)), np.array([1.0, -2.0, 3.0]), np.array([3.0, -1.0, 3.5])
    else:
        m = o3d.geometry.TriangleMesh.create_sphere(radius=0.7, resolution=12)
        m.translate((0.5, 0.0, -1.0))
        v = np.asarray(m.vertices)
        lo, hi = v.min(axis=0), v.max(axis=0)
    m.compute_vertex_normals()  # the STL writer needs normals
    path = tmp_path / f"shape{ext}"
    assert o3d.io.write_triangle_mesh(str(path), m)
    mesh, notes = load_mesh(path)
    assert isinstance(mesh, Mesh)
    assert mesh.vertices.dtype == np.float64 and mesh.faces.dtype == np.int64
    assert mesh.vertices.shape[1] == 3 and mesh.faces.shape == (len(m.triangles), 3)
    np.testing.assert_allclose(mesh.bounds, [lo, hi], atol=1e-5)
    # Closed, single-component meshes: no topology warning (STL/glTF may need a merge).
    assert not any("open" in n or "component" in n for n in notes), notes


def test_extension_is_case_insensitive(tmp_path):
    path = tmp_path / "BOX.OBJ"
    assert o3d.io.write_triangle_mesh(str(path), _box())
    mesh, _ = load_mesh(path)
    assert len(mesh.faces) == 12


def _bad_files(tmp: Path) -> dict[str, Path]:
    rng = np.random.default_rng(1)
    noise = rng.integers(0, 256, 4000, dtype=np.uint8).tobytes()
    files = {}
    for ext in (".obj", ".ply", ".glb", ".stl", ".off", ".gltf"):
        files[f"bytes{ext}"] = tmp / f"noise{ext}"
        files[f"bytes{ext}"].write_bytes(noise)
        files[f"text{ext}"] = tmp / f"text{ext}"
        files[f"text{ext}"].write_text("this is not a mesh\njust words\n")
    files["empty"] = tmp / "empty.obj"
    files["empty"].write_bytes(b"")
    files["unknown"] = tmp / "mesh.xyz"
    files["unknown"].write_text("0 0 0\n")
    files["missing"] = tmp / "nothere.ply"
    files["no_faces"] = _write_obj(tmp / "points.obj", np.eye(3), np.zeros((0, 3), int))
    v, f = _cube_soup()
    files["nan"] = _write_obj(tmp / "nan.obj", np.vstack([v[:-1], [np.nan, 0, 0]]), f)
    files["inf"] = _write_obj(tmp / "inf.obj", np.vstack([v[:-1], [0, np.inf, 0]]), f)
    grid = np.array([[x, y, 0.0] for x in range(3) for y in range(3)])
    quads = [[0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4], [3, 4, 7], [3, 7, 6]]
    files["flat"] = _write_obj(tmp / "flat.obj", grid, quads)
    tilt = grid @ np.linalg.qr(rng.normal(size=(3, 3)))[0].T  # a plane, but not axis-aligned
    files["flat_tilted"] = _write_obj(tmp / "tilted.obj", tilt, quads)
    files["point"] = _write_obj(tmp / "point.obj", np.zeros((3, 3)), [[0, 1, 2]])
    files["gltf_nobuffer"] = tmp / "broken.gltf"
    files["gltf_nobuffer"].write_text(
        '{"asset": {"version": "2.0"}, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],'
        ' "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],'
        ' "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"}],'
        ' "bufferViews": [{"buffer": 0, "byteLength": 36}],'
        ' "buffers": [{"byteLength": 36, "uri": "missing.bin"}]}')
    return files


def test_bad_inputs_raise_input_error_naming_the_path(tmp_path):
    expected = {
        "missing": "not found", "empty": "empty", "unknown": "unknown mesh format",
        "no_faces": "no faces", "nan": "NaN", "inf": "infinite", "flat": "flat",
        "flat_tilted": "flat", "point": "no extent", "gltf_nobuffer": "missing.bin",
    }
    for name, path in _bad_files(tmp_path).items():
        with pytest.raises(InputError) as info:
            load_mesh(path)
        err = info.value
        assert str(path) in str(err), name
        assert "\n" not in err.problem, (name, err.problem)
        assert err.problem, name
        if name in expected:
            assert expected[name] in err.problem, (name, err.problem)


def test_repairs_are_reported(tmp_path):
    v, f = _cube_soup()
    # Add an exact duplicate face, a zero-area (collinear) face and an unreferenced vertex.
    extra_v = np.array([[5.0, 5.0, 5.0], [0.25, 0.0, 0.0], [0.5, 0.0, 0.0], [0.75, 0.0, 0.0]])
    v2 = np.vstack([v, extra_v])
    f2 = np.vstack([f, f[:1], [[37, 38, 39]]])
    # PLY, because open3d's OBJ reader already merges identical vertices itself.
    path = tmp_path / "dirty.ply"
    dirty = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(v2), o3d.utility.Vector3iVector(f2))
    assert o3d.io.write_triangle_mesh(str(path), dirty)
    mesh, notes = load_mesh(path)
    text = " | ".join(notes)
    assert "merged 28 duplicate vertices" in text  # 36 corners -> 8 (the extras stay)
    assert "removed 1 duplicate faces" in text
    assert "removed 1 degenerate (zero-area) faces" in text
    assert "unreferenced vertices" in text
    assert mesh.vertices.shape == (8, 3) and mesh.faces.shape == (12, 3)
    # After the merge the cube is closed and in one piece.
    assert not any("open" in n or "component" in n for n in notes), notes


def test_clean_mesh_has_no_notes(tmp_path):
    path = tmp_path / "box.ply"
    assert o3d.io.write_triangle_mesh(str(path), _box())
    assert load_mesh(path)[1] == []


def test_open_mesh_and_components_are_warned(tmp_path):
    box = _box()
    v, f = np.asarray(box.vertices), np.asarray(box.triangles)
    # Drop the two triangles of one square face: 4 boundary edges.
    normals = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    keep = ~(normals[:, 2] > 0)
    mesh, notes = load_mesh(_write_obj(tmp_path / "open.obj", v, f[keep]))
    assert len(mesh.faces) == 10
    assert any(n.startswith("mesh is open (4 boundary edges)") and "winding number" in n for n in notes), notes

    other = v + [5.0, 0.0, 0.0]
    mesh, notes = load_mesh(_write_obj(tmp_path / "two.obj", np.vstack([v, other]), np.vstack([f, f + 8])))
    assert "mesh has 2 connected components: treated as one shape" in notes
    assert not any("open" in n for n in notes)


def test_loaded_arrays_are_independent_of_the_file(tmp_path):
    path = tmp_path / "box.obj"
    assert o3d.io.write_triangle_mesh(str(path), _box())
    a, _ = load_mesh(path)
    b, _ = load_mesh(path)
    assert a.vertices is not b.vertices
    np.testing.assert_array_equal(a.vertices, b.vertices)


def test_mesh_file_hash(tmp_path):
    path = tmp_path / "x.obj"
    path.write_bytes(b"v 0 0 0\n" * 1000)
    assert mesh_file_hash(path) == hashlib.sha256(path.read_bytes()).hexdigest()
    other = tmp_path / "y.obj"
    other.write_bytes(b"v 0 0 1\n" * 1000)
    assert mesh_file_hash(other) != mesh_file_hash(path)


def test_real_chair_glb():
    path = DATA / "lightsq_page" / "chair_raw.glb"
    if not path.is_file():
        pytest.skip("shared test data not available")
    mesh, notes = load_mesh(path)
    assert len(mesh.faces) == 30504
    # The chair stands along +y, about 1.8 tall, centred at the origin.
    np.testing.assert_allclose(mesh.bounds, [[-0.495, -0.9, -0.511], [0.495, 0.9, 0.511]], atol=2e-3)
    assert notes == []


def test_real_open_scan_is_warned():
    path = DATA / "classic" / "stanford_bunny.ply"
    if not path.is_file():
        pytest.skip("shared test data not available")
    _, notes = load_mesh(path)
    assert any(n.startswith("mesh is open (") for n in notes)


def test_reader_crash_becomes_input_error(tmp_path):
    """A binary PLY with a quad face indexing past the vertices segfaults open3d 0.20."""
    import struct

    header = (b"ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\n"
              b"property float y\nproperty float z\nelement face 4\n"
              b"property list uchar int vertex_indices\nend_header\n")
    verts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], "<f4").tobytes()
    faces = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3, 100000000]]
    body = b"".join(struct.pack(f"<B{len(f)}i", len(f), *f) for f in faces)
    path = tmp_path / "crash.ply"
    path.write_bytes(header + verts + body)
    with pytest.raises(InputError) as info:
        load_mesh(path)
    assert str(path) in str(info.value)


def test_isolated_reader_reports_crashes_and_hangs(tmp_path, monkeypatch):
    import os
    import signal
    import time

    from lightsq.io import mesh as mesh_module

    path = tmp_path / "box.obj"
    assert o3d.io.write_triangle_mesh(str(path), _box())
    monkeypatch.setattr(mesh_module, "_read_native", lambda p, e: os.kill(os.getpid(), signal.SIGSEGV))
    with pytest.raises(InputError, match=r"reader crashed on this file \(signal 11\)"):
        load_mesh(path)
    monkeypatch.setattr(mesh_module, "_read_native", lambda p, e: time.sleep(30))
    monkeypatch.setattr(mesh_module, "READ_TIMEOUT_S", 0.5)
    with pytest.raises(InputError, match="took longer than"):
        load_mesh(path)
