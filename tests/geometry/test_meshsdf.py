"""The mesh SDF on the grid: exact in the band and inside, and an inside test that
survives holes, flipped patches and triangle soups."""

import igl
import numpy as np
import open3d as o3d
import pytest

from lightsq.geometry import meshsdf, meshsign
from lightsq.geometry.grid import Grid

GRID = Grid(40)
R = 0.6


def _sphere(resolution=30):
    m = o3d.geometry.TriangleMesh.create_sphere(radius=R, resolution=resolution)
    return np.asarray(m.vertices, float), np.asarray(m.triangles, np.int64)


def _box(half=(0.6, 0.4, 0.5), subdivisions=0):
    m = o3d.geometry.TriangleMesh.create_box(*(2 * np.asarray(half)))
    if subdivisions:
        m = m.subdivide_midpoint(subdivisions)
    v = np.asarray(m.vertices, float) - np.asarray(half)
    return v, np.asarray(m.triangles, np.int64)


def _fine_box():
    return _box(subdivisions=4)


def _brute(v, f, grid):
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(v.astype(np.float32), f.astype(np.uint32))
    return scene.compute_distance(o3d.core.Tensor(grid.centers().astype(np.float32))).numpy().reshape(grid.shape)


def test_sphere_distances_exact_in_the_band_and_close_beyond():
    v, f = _sphere()
    sdf, used = meshsdf.signed_distance(v, f, GRID, band=3)
    assert used == "winding"
    exact = _brute(v, f, GRID)
    near = exact < 3 * GRID.voxel
    np.testing.assert_allclose(np.abs(sdf[near]), exact[near], atol=1e-5)
    far = ~near
    assert far.any() and (far & (sdf < 0)).any()
    # Beyond the band, the distance to a real surface point: never below the true one,
    # and the propagation keeps it close.
    err = np.abs(sdf[far]) - exact[far]
    assert err.min() >= -1e-5 and err.max() <= 1.5 * GRID.voxel and err.mean() < 0.05 * GRID.voxel
    # and the sign is right everywhere (the sphere is closed).
    radius = np.linalg.norm(GRID.centers(), axis=1).reshape(GRID.shape)
    clear = np.abs(radius - R) > 0.02
    np.testing.assert_array_equal((sdf < 0)[clear], (radius < R)[clear])


def test_band_covers_every_voxel_within_its_width():
    v, f = _box()
    width = 2
    band, sealed = meshsdf.surface_band(v, f, GRID, width, seal=3)
    exact = _brute(v, f, GRID)
    assert band[exact <= width * GRID.voxel].all()
    assert np.array_equal(band, meshsdf.surface_band(v, f, GRID, width)[0]) and (sealed >= band).all()
    # and only voxels near it: a band voxel is within width + 1/2 of a sampled voxel's
    # cube, whose own surface point is at most the cube's diagonal away
    assert exact[band].max() <= (width + 0.5 + np.sqrt(3.0)) * GRID.voxel
    assert not band.all()


def test_split_long_edges_keeps_the_winding_number():
    v, f = _box()
    v2, f2 = meshsign.split_long_edges(v, f, 0.1)
    tri = v2[f2]
    assert np.linalg.norm(tri - np.roll(tri, -1, axis=1), axis=2).max() <= 0.1
    pts = np.random.default_rng(0).uniform(-0.8, 0.8, (300, 3))
    exact = igl.winding_number(v, f, pts)            # direct sum over the 12 triangles
    # Splitting changes nothing but the Barnes-Hut approximation's error (~1e-3).
    np.testing.assert_allclose(meshsign.winding_number(v2, f2, pts, max_edge=10.0), exact, atol=1e-2)
    np.testing.assert_allclose(meshsign.winding_number(v, f, pts), exact, atol=1e-2)


def _patches_removed(v, f, n_patches, share, seed=0):
    """Faces minus ``n_patches`` round patches of about ``share`` of them in all."""
    rng = np.random.default_rng(seed)
    centroids = v[f].mean(axis=1)
    keep = np.ones(len(f), bool)
    per = int(share * len(f) / n_patches)
    for c in centroids[rng.choice(len(f), n_patches, replace=False)]:
        keep[np.argsort(np.linalg.norm(centroids - c, axis=1))[:per]] = False
    return f[keep]


@pytest.mark.parametrize("mesh", [_sphere, _fine_box])
def test_winding_sign_survives_holes(mesh):
    v, f = mesh()
    closed, _ = meshsdf.signed_distance(v, f, GRID)
    holed_faces = _patches_removed(v, f, 4, 0.05)
    holed, used = meshsdf.signed_distance(v, holed_faces, GRID, sign="auto")
    assert used == "winding"
    wrong = np.count_nonzero((closed < 0) != (holed < 0))
    assert wrong <= 0.01 * np.count_nonzero(closed < 0)
    # The ray vote it replaced does no better.
    rays, _ = meshsdf.signed_distance(v, holed_faces, GRID, sign="rays")
    assert np.count_nonzero((closed < 0) != (rays < 0)) >= wrong


def test_flipped_patches_are_reoriented():
    v, f = _sphere()
    flipped = f.copy()
    top = v[f].mean(axis=1)[:, 2] > 0.2
    flipped[top] = flipped[top][:, ::-1]
    sdf, used = meshsdf.signed_distance(v, flipped, GRID)
    ref, _ = meshsdf.signed_distance(v, f, GRID)
    assert used == "winding"
    np.testing.assert_array_equal(sdf < 0, ref < 0)


def test_unorientable_soup_falls_back_to_rays():
    v, f = _box()
    # Every triangle on its own vertices, each with a random orientation: no patch can
    # be oriented, and the winding numbers cancel.
    soup_v = v[f].reshape(-1, 3)
    soup_f = np.arange(len(soup_v)).reshape(-1, 3)
    flip = np.random.default_rng(2).random(len(soup_f)) < 0.5
    soup_f[flip] = soup_f[flip][:, ::-1]
    sdf, used = meshsdf.signed_distance(soup_v, soup_f, GRID, sign="auto")
    assert used == "rays"
    ref, _ = meshsdf.signed_distance(v, f, GRID)
    assert np.count_nonzero((sdf < 0) != (ref < 0)) <= 0.01 * np.count_nonzero(ref < 0)
    with pytest.raises(ValueError, match="sign"):
        meshsdf.MeshSDF(v, f, sign="parity")


def test_overlapping_shells_are_inside_wherever_either_holds_the_point():
    v, f = _sphere()
    shifted = v + np.array([0.35, 0.0, 0.0])
    both_v = np.vstack([v, shifted])
    both_f = np.vstack([f, f + len(v)])
    sdf, used = meshsdf.signed_distance(both_v, both_f, GRID)
    assert used == "winding"
    c = GRID.centers()
    inside = (np.linalg.norm(c, axis=1) < R) | (np.linalg.norm(c - [0.35, 0, 0], axis=1) < R)
    clear = (np.abs(np.linalg.norm(c, axis=1) - R) > 0.02) & \
        (np.abs(np.linalg.norm(c - [0.35, 0, 0], axis=1) - R) > 0.02)
    np.testing.assert_array_equal((sdf.reshape(-1) < 0)[clear], inside[clear])


def test_a_groove_between_touching_sheets_leaves_no_false_cavity():
    # The L-bracket's arm stands on its base with flush sides: the two rounded edges
    # meet in a slit-thin groove, where closest points can land on the wrong sheet and
    # the pseudonormal called 98 voxels up to 3.4 V deep "outside".
    from lightsq import shapes

    parts = shapes.l_bracket()
    v, f = shapes.union_mesh(parts, resolution=96)
    grid = Grid(100)
    center, scale = meshsdf.normalization(v, grid, 2.0)
    sdf, used = meshsdf.signed_distance((v - center) / scale, f, grid)
    assert used == "winding"
    truth, _ = shapes.union_sdf(grid.centers() * scale + center, parts)
    clear = np.abs(truth) > 1.5 * grid.voxel * scale
    np.testing.assert_array_equal((sdf.reshape(-1) < 0)[clear], (truth < 0)[clear])


def test_closed_coherent_surfaces_are_told_from_open_and_flipped_ones():
    v, f = _sphere()
    assert meshsign.closed_shells(f) is not None
    assert meshsign.closed_shells(f[:, ::-1]) is not None       # inside out, still coherent
    assert meshsign.closed_shells(f[1:]) is None                # a hole
    flipped = f.copy()
    flipped[:10] = flipped[:10, ::-1]
    assert meshsign.closed_shells(flipped) is None              # a flipped patch
    assert meshsign.closed_shells(np.vstack([f, f[:1]])) is None  # an edge with three faces


def test_inward_shells_of_a_closed_mesh_are_turned_by_their_volume():
    v, f = _sphere()
    far = v + np.array([3.0, 0.0, 0.0])
    both_v, both_f = np.vstack([v, far]), np.vstack([f, f[:, ::-1] + len(v)])
    out = meshsign.outward_by_volume(both_v, both_f, meshsign.closed_shells(both_f))
    np.testing.assert_array_equal(out[:len(f)], f)             # outward already: untouched
    np.testing.assert_array_equal(out[len(f):], f + len(v))     # inward: turned back


def test_shells_touching_at_a_vertex_are_turned_apart():
    # two tetrahedra sharing one vertex, the second inside out: every edge has two faces
    # (closed, coherent), but one vertex joins the shells
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1],
                  [-1, 0, 0], [0, -1, 0], [0, 0, -1]], float)
    tet = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    other = np.array([[0, 4, 5], [0, 6, 4], [0, 5, 6], [4, 6, 5]])   # outward as given
    f = np.vstack([tet, other[:, ::-1]])                           # ... and turned inward
    shells = meshsign.closed_shells(f)
    assert shells is not None and len(np.unique(shells)) == 2
    out = meshsign.outward_by_volume(v, f, shells)
    vol = np.einsum("ij,ij->i", v[out[:, 0]], np.cross(v[out[:, 1]], v[out[:, 2]]))
    assert vol[:4].sum() > 0 and vol[4:].sum() > 0


def test_an_inside_out_closed_mesh_gets_the_same_sdf_without_the_winding_probe(monkeypatch):
    v, f = _sphere()
    ref, _ = meshsdf.signed_distance(v, f, GRID)
    monkeypatch.setattr(meshsign, "winding_number",
                        lambda *a, **k: pytest.fail("a closed, coherent mesh needs no probe"))
    monkeypatch.setattr(meshsign, "oriented_outward",
                        lambda *a, **k: pytest.fail("nor the per-patch orientation"))
    sdf, used = meshsdf.signed_distance(v, f[:, ::-1], GRID)
    assert used == "winding"
    np.testing.assert_array_equal(sdf < 0, ref < 0)
    band = np.abs(ref) < 2 * GRID.voxel      # exact there, to float32 closest points
    np.testing.assert_allclose(sdf[band], ref[band], atol=1e-6)


@pytest.mark.parametrize("band, seal, passes", [(3, 0, 2), (2, 2, 0), (2, 5, 1)])
def test_other_band_seal_and_pass_settings_keep_the_distances(band, seal, passes):
    # a wider band than the sealing cube, no sweeps asked, or a wider seal: every voxel
    # still gets a real surface point and the right side
    v, f = _sphere()
    sdf, _ = meshsdf.signed_distance(v, f, GRID, band=band, seal=seal, passes=passes)
    exact = _brute(v, f, GRID)
    err = np.abs(sdf) - exact
    assert err.min() >= -1e-5 and err.max() <= 1.5 * GRID.voxel
    radius = np.linalg.norm(GRID.centers(), axis=1).reshape(GRID.shape)
    clear = np.abs(radius - R) > 0.02
    np.testing.assert_array_equal((sdf < 0)[clear], (radius < R)[clear])


def test_no_inside_voxel_lies_beyond_the_surface_extents():
    v, f = _sphere()
    inside = np.linalg.norm(GRID.centers(), axis=1).reshape(GRID.shape) < R
    kept = inside.copy()
    stray = inside.copy()
    stray[:3, :3, :3] = True          # a grid corner, far outside the sphere's hull
    stray[20, 20, 36] = True          # beyond the top, on the axis
    assert meshsdf.clip_to_extents(stray, v, GRID) == 28
    np.testing.assert_array_equal(stray, kept)
    assert meshsdf.clip_to_extents(kept, v, GRID) == 0 and (kept == inside).all()


def test_a_ray_vote_cannot_fill_space_beyond_the_hull():
    # A closed cube over a wide open sheet: a ray from below the sheet crosses it once and
    # the cube twice, so about half the rays vote "inside" there; below the sheet is
    # outside the pair's hull.
    cube_v, cube_f = _box(half=(0.2, 0.2, 0.2))
    cube_v = cube_v + (0.0, 0.0, 0.3)
    sheet_v = np.array([(-0.8, -0.8, -0.2), (0.8, -0.8, -0.2), (0.8, 0.8, -0.2), (-0.8, 0.8, -0.2)])
    v = np.vstack([cube_v, sheet_v])
    f = np.vstack([cube_f, np.array([(0, 1, 2), (0, 2, 3)]) + len(cube_v)])
    sdf, used = meshsdf.signed_distance(v, f, GRID, sign="rays")
    assert used == "rays"
    z = GRID.centers()[:, 2].reshape(GRID.shape)
    assert not (sdf < 0)[z < -0.2].any()
    c = GRID.centers().reshape(GRID.shape + (3,))
    in_cube = np.all(np.abs(c - (0.0, 0.0, 0.3)) < 0.2 - GRID.voxel, axis=-1)
    assert (sdf < 0)[in_cube].all()
