"""Hostile mesh files: bombs load or fail within 10 s and 1 GB, glTF files read only
beside themselves, OBJ faces must name vertices; each failure is one InputError naming
the file."""

import json
import struct
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from robust_cli import BOX_FACES, BOX_VERTICES, write_obj
from lightsq.errors import InputError
from lightsq.io import load_mesh

#: Runs load_mesh(argv[1]) with 1 GB more address space than the imports took, and
#: prints the outcome, the seconds it took and the peak resident memory (MB).
_BOUNDED = """
import resource, sys, time
from lightsq.io import load_mesh
from lightsq.errors import InputError
vm = next(int(l.split()[1]) for l in open('/proc/self/status') if l.startswith('VmSize'))
limit = vm * 1024 + (1 << 30)
resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
start = time.perf_counter()
try:
    load_mesh(sys.argv[1])
    outcome = "loaded"
except InputError as err:
    outcome = "error: " + str(err)
# VmHWM, not ru_maxrss of itself: Linux carries the forking process's peak across exec, and
# a test worker that ran pipelines in process holds far more than this child ever does.
own = next(int(l.split()[1]) for l in open('/proc/self/status') if l.startswith('VmHWM'))
peak = max(own, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)
print(outcome, "|", round(time.perf_counter() - start, 2), "|", peak // 1024)
"""


def _bounded_load(path):
    res = subprocess.run([sys.executable, "-c", _BOUNDED, str(path)], capture_output=True,
                         text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    outcome, seconds, peak_mb = res.stdout.strip().rsplit("|", 2)
    return outcome.strip(), float(seconds), int(peak_mb)


def _glb(doc: dict, blob: bytes) -> bytes:
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    blob += b"\0" * (-len(blob) % 4)
    body = struct.pack("<II", len(js), 0x4E4F534A) + js + struct.pack("<II", len(blob), 0x004E4942) + blob
    return struct.pack("<III", 0x46546C67, 2, 12 + len(body)) + body


def _box_gltf(nodes=None, scene_nodes=(0,), uri=None):
    """A glTF document of the box, its buffer in the BIN chunk or at ``uri``, and the blob."""
    pos = BOX_VERTICES.astype(np.float32).tobytes()
    idx = BOX_FACES.astype(np.uint32).tobytes()
    blob = pos + idx
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": list(scene_nodes)}],
           "nodes": nodes or [{"mesh": 0}],
           "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
           "buffers": [{"byteLength": len(blob), **({"uri": uri} if uri else {})}],
           "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": len(pos)},
                           {"buffer": 0, "byteOffset": len(pos), "byteLength": len(idx)}],
           "accessors": [{"bufferView": 0, "componentType": 5126, "count": 8, "type": "VEC3"},
                         {"bufferView": 1, "componentType": 5125, "count": 36, "type": "SCALAR"}]}
    return doc, blob


def _node_bomb(levels=60):
    # Node k lists node k+1 twice: 2^levels instances of the box at the bottom.
    nodes = [{"children": [k + 1, k + 1]} for k in range(levels)] + [{"mesh": 0}]
    doc, blob = _box_gltf(nodes=nodes)
    return _glb(doc, blob)


BOMBS = {
    "claims.off": b"OFF\n100000000 1 0\n0 0 0\n",
    "claims.ply": (b"ply\nformat binary_little_endian 1.0\nelement vertex 100000000\n"
                   b"property float x\nproperty float y\nproperty float z\nelement face 1\n"
                   b"property list uchar int vertex_indices\nend_header\n" + b"\0" * 12),
    "claims.stl": b"\0" * 80 + struct.pack("<I", 100_000_000) + b"\0" * 50,
    "nodes.glb": _node_bomb(),
}


@pytest.mark.parametrize("name", sorted(BOMBS))
def test_bomb_fails_quickly_in_bounded_memory(tmp_path, name):
    path = tmp_path / name
    path.write_bytes(BOMBS[name])
    outcome, seconds, peak_mb = _bounded_load(path)
    assert outcome.startswith(f"error: {path}: "), outcome
    assert seconds < 10 and peak_mb < 1024, (seconds, peak_mb)


def test_gltf_instances_are_bounded_but_modest_instancing_loads(tmp_path):
    doc, blob = _box_gltf(nodes=[{"children": [1, 1]}, {"children": [2, 2]}, {"mesh": 0}])
    (tmp_path / "four.glb").write_bytes(_glb(doc, blob))
    mesh, _ = load_mesh(tmp_path / "four.glb")
    assert len(mesh.vertices) == 8  # four coincident boxes merge into one


def test_percent_encoded_buffer_uri_is_decoded(tmp_path):
    doc, blob = _box_gltf(uri="my%20box.bin")
    (tmp_path / "my box.bin").write_bytes(blob)
    (tmp_path / "box.gltf").write_text(json.dumps(doc))
    mesh, _ = load_mesh(tmp_path / "box.gltf")
    assert len(mesh.faces) == 12


@pytest.mark.parametrize("uri", ["/etc/hostname", "../outside.bin", "sub/../../outside.bin",
                                 "%2E%2E/outside.bin", "file:///etc/hostname"])
def test_buffer_uri_outside_the_files_folder_is_refused(tmp_path, uri):
    folder = tmp_path / "model"
    (folder / "sub").mkdir(parents=True)
    doc, blob = _box_gltf(uri=uri)
    (tmp_path / "outside.bin").write_bytes(blob)
    (folder / "box.gltf").write_text(json.dumps(doc))
    with pytest.raises(InputError, match="refused") as err:
        load_mesh(folder / "box.gltf")
    assert str(folder / "box.gltf") in str(err.value) and "\n" not in str(err.value)


def test_obj_face_with_a_missing_vertex_is_refused(tmp_path):
    faces = np.vstack([BOX_FACES, [[0, 1, 8]]])  # vertex 9 (1-based) does not exist
    path = write_obj(tmp_path / "bad.obj", faces=faces)
    with pytest.raises(InputError, match=r"refers to vertex 9, but only 8"):
        load_mesh(path)
    relative = tmp_path / "relative.obj"
    relative.write_text(write_obj(tmp_path / "b.obj").read_text() + "f -1 -2 -9\n")
    with pytest.raises(InputError, match=r"vertex -9"):
        load_mesh(relative)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(fmt=st.sampled_from(["off", "ply"]),
       counts=st.tuples(st.integers(-10, 10**12), st.integers(-10, 10**12)),
       body=st.binary(max_size=64))
def test_malformed_header_is_an_input_error_or_a_mesh(tmp_path, fmt, counts, body):
    nv, nf = counts
    if fmt == "off":
        data = f"OFF\n{nv} {nf} 0\n".encode() + body
    else:
        data = (f"ply\nformat ascii 1.0\nelement vertex {nv}\nproperty float x\nproperty float y\n"
                f"property float z\nelement face {nf}\nproperty list uchar int vertex_indices\n"
                "end_header\n").encode() + body
    path = tmp_path / f"h.{fmt}"
    path.write_bytes(data)
    if nv * 3 + nf * 4 > len(data) or min(nv, nf) < 0:
        with pytest.raises(InputError, match="header claims"):
            load_mesh(path)
    else:
        try:
            load_mesh(path)
        except InputError as err:
            assert str(err).startswith(f"{path}: ") and "\n" not in str(err)


@pytest.mark.parametrize("scale, words", [(1e40, "exceed the 32-bit"), (1e-300, "too small")])
def test_obj_coordinates_beyond_single_precision_give_the_reason(tmp_path, scale, words):
    path = write_obj(tmp_path / "box.obj", BOX_VERTICES * scale)
    with pytest.raises(InputError, match=words):
        load_mesh(path)


def test_obj_at_large_but_representable_scale_loads(tmp_path):
    mesh, _ = load_mesh(write_obj(tmp_path / "box.obj", BOX_VERTICES * 1e30))
    assert np.ptp(mesh.vertices, axis=0).max() == pytest.approx(3e30, rel=1e-6)
