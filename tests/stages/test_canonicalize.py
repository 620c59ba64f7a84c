"""canonicalize + orient: a turned input is abstracted in its canonical axes, and every
output still overlays the input."""

import json

import numpy as np
import open3d as o3d
import pytest
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

import lightsq
from lightsq import shapes
from lightsq.api import load_config
from lightsq.app import run_job
from lightsq.geometry import superquadric as sq
from lightsq.io import load_primitives
from lightsq.io.gltf import parse_glb, read_gltf_triangles
from lightsq.io.mesh import Mesh
from lightsq.primitives import IDENTITY, Frame
from lightsq.stages.canonicalize import KeepInput, MinimumBox, Orient, PrincipalAxes

TILT = Rotation.from_euler("xyz", [30, 45, 20], degrees=True).as_matrix()
FAST = ["stage.voxelize.resolution=48"]  # at 32^3 the carving fill stops at one primitive


def _tilted_table():
    parts = shapes.turn(shapes.table(), TILT)
    v, f = shapes.union_mesh(parts, resolution=48)
    return parts, Mesh(v + [3.0, -1.0, 0.5], f)  # off the origin too: centre and turn compose


def _write_ply(mesh, path):
    o3d.io.write_triangle_mesh(str(path), o3d.geometry.TriangleMesh(
        o3d.utility.Vector3dVector(mesh.vertices), o3d.utility.Vector3iVector(mesh.faces.astype(np.int32))))
    return path


@pytest.mark.parametrize("stage", [KeepInput(), PrincipalAxes(), MinimumBox()],
                         ids=["none", "pca", "min_box"])
def test_orient_maps_the_input_onto_the_grid_the_canonical_mesh_was_sampled_on(stage):
    _, mesh = _tilted_table()
    out = stage(mesh)
    R = out["orientation"]
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.isclose(np.linalg.det(R), 1.0)
    np.testing.assert_allclose(out["canonical_mesh"].vertices, mesh.vertices @ R)
    canonical = Frame(center=(0.2, -0.1, 0.3), scale=0.7)  # as voxelize would make it
    frame = Orient()(canonical, R)["frame"]
    np.testing.assert_allclose(frame.to_normalized(mesh.vertices),
                               canonical.to_normalized(out["canonical_mesh"].vertices), atol=1e-12)
    np.testing.assert_allclose(frame.to_world(frame.to_normalized(mesh.vertices)), mesh.vertices, atol=1e-12)


def test_min_box_squares_a_tilted_asset_and_none_leaves_it():
    _, mesh = _tilted_table()
    R = MinimumBox()(mesh)["orientation"]
    M = TILT.T @ R  # the table's own axes, reordered: a signed permutation
    np.testing.assert_allclose(np.abs(M).max(axis=1), 1, atol=5e-3)
    assert np.array_equal(KeepInput()(mesh)["orientation"], np.eye(3))
    assert KeepInput()(mesh)["canonical_mesh"] is mesh  # same content: voxelize's cache holds


def _deep_inside(parts, n=4000, depth=0.03):
    lo = np.min([p[3] - np.abs(p[2]) @ p[1] for p in parts], axis=0)
    hi = np.max([p[3] + np.abs(p[2]) @ p[1] for p in parts], axis=0)
    pts = np.random.default_rng(0).uniform(lo, hi, size=(n, 3))
    return pts[shapes.union_sdf(pts, parts)[0] < -depth]


def _share_inside(points, abstraction):
    p = abstraction.frame.to_normalized(points)
    inside = np.zeros(len(p), dtype=bool)
    for prim in abstraction.primitives:
        inside |= sq.inside(p, *prim.params())
    return float(inside.mean())


def test_every_output_of_a_turned_input_overlays_it(tmp_path):
    parts, mesh = _tilted_table()
    parts = [(e, a, R, t + [3.0, -1.0, 0.5]) for e, a, R, t in parts]
    path = _write_ply(mesh, tmp_path / "tilted table.ply")
    run = tmp_path / "run"
    lightsq.abstract(path, pipeline="carve", run_dir=run, physics=True,
                     overrides=[f"cache.dir={tmp_path / 'cache'}", *FAST])
    doc = json.loads((run / "primitives.json").read_text())
    assert doc["format"] == "lightsq/primitives@2"
    ab = load_primitives(run / "primitives.json")
    assert ab.frame.rotation != IDENTITY

    # the union of the primitives, taken to world by the frame, fills the input
    inner = _deep_inside(parts)
    assert _share_inside(inner, ab) > 0.9
    unturned = lightsq.Abstraction(Frame(ab.frame.center, ab.frame.scale), ab.primitives)
    assert _share_inside(inner, unturned) < 0.6  # the rotation is what makes it fit

    # every tessellated output lies on the input's surface, in its coordinates
    near = cKDTree(mesh.vertices)
    size = float(np.ptp(mesh.vertices, axis=0).max())

    def on_surface(points, share=0.9):
        d, _ = near.query(points)
        assert np.mean(d < 0.06 * size) > share

    glb, _, _ = read_gltf_triangles(run / "primitives.glb")
    on_surface(glb, 0.8)
    usd = pytest.importorskip("pxr.Usd")
    stage = usd.Stage.Open(str(run / "primitives.usda"))
    points = np.concatenate([np.asarray(p.GetAttribute("points").Get()) for p in stage.Traverse()
                             if p.GetTypeName() == "Mesh"])
    np.testing.assert_allclose(np.sort(points, axis=0), np.sort(glb, axis=0), atol=1e-5)
    parts_v, _, _ = read_gltf_triangles(run / "parts.glb")
    np.testing.assert_allclose(parts_v.min(0), mesh.vertices.min(0), atol=1e-5)
    np.testing.assert_allclose(parts_v.max(0), mesh.vertices.max(0), atol=1e-5)
    errors = [n["extras"]["fit_error"] for n in _glb_nodes(run / "parts.glb")]
    assert np.median(errors) < 0.02 * size  # faces were matched to primitives in the right place
    obj = np.concatenate([np.loadtxt(p, usecols=(1, 2, 3), comments=("#", "f"))
                          for p in sorted((run / "physics" / "meshes").glob("p*.obj"))])
    on_surface(obj, 0.8)


def _glb_nodes(path):
    doc, _ = parse_glb(path.read_bytes())
    return [n for n in doc["nodes"] if "fit_error" in n.get("extras", {})]


def test_the_canonicalization_is_in_the_cache_key_and_metrics_stay_in_the_input_frame(tmp_path):
    _, mesh = _tilted_table()
    path = _write_ply(mesh, tmp_path / "t.ply")
    cache = [f"cache.dir={tmp_path / 'cache'}", *FAST]
    square = run_job(load_config("carve", [f"input={path}", *cache]), None)
    turned = run_job(load_config("carve", [f"input={path}", *cache, "stage/canonicalize=none"]), None)
    assert "voxelize" not in turned.metrics["cache_hits"]
    assert "reference" in turned.metrics["cache_hits"]  # the input's side does not move
    # measured against the input either way; squared up, the axis-aligned fill covers more
    assert square.metrics["cd"] < 0.05 and turned.metrics["cd"] < 0.05
    assert square.metrics["iou"] > turned.metrics["iou"] + 0.02
