"""Canonical orientation: known answers on boxes, the keep-upright rule, determinism."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from lightsq import shapes
from lightsq.geometry import orientation

TILT = Rotation.from_euler("xyz", [30, 45, 20], degrees=True).as_matrix()
SPIN = Rotation.from_euler("z", 30, degrees=True).as_matrix()


def _mesh(parts, rotation=np.eye(3), resolution=40):
    return shapes.union_mesh(shapes.turn(parts, rotation), resolution=resolution)


BOX = [shapes.part([0.2, 0.2], [0.8, 0.5, 0.2], [0, 0, 0])]
CUBE = [shapes.part([0.2, 0.2], [0.5, 0.5, 0.5], [0, 0, 0])]
SPHERE = [shapes.part([1, 1], [0.5, 0.5, 0.5], [0, 0, 0])]
CYLINDER = [shapes.part([0.2, 1], [0.3, 0.3, 0.7], [0, 0, 0])]


def _is_signed_permutation(M, atol):
    return np.allclose(np.sort(np.abs(M), axis=1)[:, :2], 0, atol=atol) and \
        np.allclose(np.abs(M).max(axis=1), 1, atol=atol)


def test_nearest_to_input_keeps_the_axes_and_turns_least():
    R = Rotation.from_euler("xyz", [10, -5, 100], degrees=True).as_matrix()
    out = orientation.nearest_to_input(R)
    assert np.isclose(np.linalg.det(out), 1.0)
    assert _is_signed_permutation(R.T @ out, 1e-12)  # same axes, reordered and signed
    # the 100 degree spin about z is read as a 10 degree one the other way: 15 degrees in all
    assert np.degrees(np.arccos((np.trace(out) - 1) / 2)) < 16
    np.testing.assert_allclose(orientation.nearest_to_input(np.eye(3)[:, [1, 2, 0]]), np.eye(3))


def test_principal_axes_of_a_box_are_its_edges_longest_first():
    v, f = _mesh(BOX, TILT)
    axes = orientation.pca_axes(v, f)
    np.testing.assert_allclose(np.abs(np.sum(axes * TILT, axis=0)), 1, atol=1e-3)


def test_an_upright_box_is_left_alone():
    R, rule = orientation.min_box_rotation(*_mesh(BOX))
    assert rule == "input" and np.array_equal(R, np.eye(3))


def test_a_tilted_box_is_turned_square_to_its_edges():
    v, f = _mesh(BOX, TILT)
    R, rule = orientation.min_box_rotation(v, f)
    assert rule == "tilt"
    assert _is_signed_permutation(TILT.T @ R, 5e-3)
    y = v @ R  # the canonical mesh fills its axis-aligned box: volume 1.6 x 1.0 x 0.4
    assert np.prod(np.ptp(y, axis=0)) < 1.02 * np.prod(np.ptp(v @ TILT, axis=0))


def test_a_spun_asset_is_turned_about_its_up_axis_only():
    v, f = _mesh(BOX, SPIN)
    R, rule = orientation.min_box_rotation(v, f)
    assert rule == "turn"
    np.testing.assert_allclose(R[:, 2], [0, 0, 1], atol=1e-9)  # up stays up
    assert _is_signed_permutation(SPIN.T @ R, 5e-3)


def test_a_nearly_square_upright_asset_keeps_the_input_axes():
    # the figure's smallest box is a little turned (round limbs); within `keep` it stays
    R, rule = orientation.min_box_rotation(*_mesh(shapes.figure()))
    assert rule == "input" and np.array_equal(R, np.eye(3))


def test_an_askew_smallest_box_that_squares_nothing_does_not_tip_the_asset():
    # a round body with a long rod through it on a slant (a tail, a swept wing): the box
    # along the rod is less than half the input's, but turning squares no surface
    rod = Rotation.from_euler("xyz", [0, 50, 35], degrees=True).as_matrix()
    v, f = _mesh([shapes.part([1, 1], [0.35, 0.3, 0.3], [0, 0, 0]),
                  shapes.part([1, 1], [1.2, 0.08, 0.08], [0, 0, 0], rod)], resolution=48)
    R_volume, rule = orientation.min_box_rotation(v, f, min_gain=0.0)
    assert rule == "tilt"
    assert orientation.surface_alignment(v, f, R_volume) - orientation.surface_alignment(v, f, np.eye(3)) < 0.03
    R, rule = orientation.min_box_rotation(v, f)
    assert rule == "input" and np.array_equal(R, np.eye(3))


def test_surface_alignment_is_one_for_a_box_along_the_axes():
    v, f = _mesh(BOX)
    assert orientation.surface_alignment(v, f, np.eye(3)) > 0.97
    assert orientation.surface_alignment(v, f, TILT) < 0.85


@pytest.mark.parametrize("parts", [CUBE, SPHERE, CYLINDER], ids=["cube", "sphere", "cylinder"])
@pytest.mark.parametrize("pose", [np.eye(3), TILT], ids=["upright", "tilted"])
def test_symmetric_shapes_get_one_rotation_however_perturbed(parts, pose):
    v, f = _mesh(parts, pose, resolution=32)
    R0, _ = orientation.min_box_rotation(v, f)
    R1, _ = orientation.min_box_rotation(v.copy(), f.copy())
    assert np.array_equal(R0, R1)
    rng = np.random.default_rng(0)
    for _ in range(3):
        noisy = v + rng.normal(scale=1e-5, size=v.shape)
        R, _ = orientation.min_box_rotation(noisy, f)
        np.testing.assert_allclose(R, R0, atol=1e-2)  # within half a degree
    if pose is not TILT:
        np.testing.assert_array_equal(R0, np.eye(3))


DUMBBELL = shapes.dumbbell()


def _snowman_hat_turn(R, pose):
    """Degrees by which the snowman's square hat sits off the canonical axes (mod 90)."""
    edge, axis = R.T @ (pose @ [1.0, 0, 0]), R.T @ (pose @ [0, 0, 1.0])
    k = int(np.argmax(np.abs(axis)))           # the canonical axis the snowman stands on
    a, b = [edge[j] for j in range(3) if j != k]
    angle = np.degrees(np.arctan2(abs(b), abs(a))) % 90.0
    return min(angle, 90.0 - angle)


@pytest.mark.parametrize("pose", [TILT, Rotation.from_euler("xyz", [60, -20, 10], degrees=True).as_matrix()],
                         ids=["tilted", "steep"])
def test_a_tilted_shape_of_revolution_is_set_on_its_axis(pose):
    v, f = _mesh(DUMBBELL, pose, resolution=48)
    axis = orientation.revolution_axis(v, f)
    assert axis is not None
    assert abs(axis @ (pose @ [1.0, 0, 0])) > 0.999          # the bar's direction
    R, rule = orientation.min_box_rotation(v, f)
    assert rule == "axis"
    # the canonical frame has the bar along an axis: the nearest one, by the least turn
    along = np.abs(R.T @ (pose @ [1.0, 0, 0]))
    assert along.max() > 0.999
    assert int(np.argmax(along)) == int(np.argmax(np.abs(axis)))


def test_an_upright_shape_of_revolution_is_left_alone():
    # (at 48^3 and coarser the facets of a round body can square 2 % more of the surface
    # turned 45 degrees about its axis, which is harmless there and left to min_gain)
    R, rule = orientation.min_box_rotation(*_mesh(DUMBBELL, resolution=64))
    assert rule == "axis"
    np.testing.assert_array_equal(R, np.eye(3))


@pytest.mark.parametrize("pose", [SPIN, TILT, Rotation.from_euler("xyz", [-35, 50, 60], degrees=True).as_matrix()],
                         ids=["spun", "tilted", "askew"])
def test_a_snowman_is_turned_about_its_axis_to_square_its_hat(pose):
    v, f = _mesh(shapes.snowman(), pose, resolution=64)
    R, rule = orientation.min_box_rotation(v, f)
    assert rule == "axis"
    axis = orientation.revolution_axis(v, f)
    along = abs(R.T @ (pose @ [0, 0, 1.0]))
    assert along.max() > 0.999                                  # its axis on an axis,
    assert int(np.argmax(along)) == int(np.argmax(np.abs(axis)))  # the nearest one
    assert _snowman_hat_turn(R, pose) < 2.0                   # the hat square (0.5 deg steps)
    # with the turn about the axis off, the spun snowman keeps its hat where it was
    R_kept, _ = orientation.min_box_rotation(v, f, revolution_gain=1.0)
    if pose is SPIN:
        assert _snowman_hat_turn(R_kept, pose) > 25.0


@pytest.mark.parametrize("parts", [shapes.table(), shapes.figure(), CUBE, SPHERE],
                         ids=["table", "figure", "cube", "sphere"])
def test_shapes_with_no_single_axis_of_revolution_have_none(parts):
    v, f = _mesh(parts, TILT, resolution=40)
    assert orientation.revolution_axis(v, f) is None


def test_a_nearly_round_body_with_a_slanted_rod_is_no_shape_of_revolution():
    # the askew tail of test_an_askew_smallest_box...: round about the rod to a glance
    # (one distinct second moment), but the body's ellipsoid is not
    rod = Rotation.from_euler("xyz", [0, 50, 35], degrees=True).as_matrix()
    v, f = _mesh([shapes.part([1, 1], [0.35, 0.3, 0.3], [0, 0, 0]),
                  shapes.part([1, 1], [1.2, 0.08, 0.08], [0, 0, 0], rod)], resolution=48)
    assert orientation.revolution_axis(v, f) is None
