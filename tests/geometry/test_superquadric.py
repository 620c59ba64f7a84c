import numpy as np
import pytest

from lightsq.geometry import superquadric as sq


def _rot(w):
    return sq.rotation_from_increment(np.eye(3), np.asarray(w, float))


@pytest.mark.parametrize("shape", [(0.4, 1.3), (0.1, 0.1), (1.9, 1.9), (1.0, 0.25)])
def test_jacobian_matches_finite_differences(shape):
    rng = np.random.default_rng(1)
    R, t = _rot([0.3, -0.5, 0.8]), np.array([0.1, -0.2, 0.3])
    scale = np.array([0.3, 0.5, 0.2])
    x = rng.normal(size=(300, 3)) * 0.4 + t
    phi, jac = sq.radial_sdf_jacobian(x, shape, scale, R, t)

    def f(th):
        return sq.radial_sdf(x, th[0:2], np.exp(th[2:5]), sq.rotation_from_increment(R, th[5:8]),
                             th[8:11])

    th0 = np.r_[shape, np.log(scale), 0, 0, 0, t]
    h = 1e-6
    num = np.stack([(f(th0 + h * e) - f(th0 - h * e)) / (2 * h) for e in np.eye(11)], axis=1)
    assert np.allclose(phi, f(th0))
    assert np.allclose(jac, num, atol=1e-5 * (1 + np.abs(num).max()))


def test_sign_and_zero_level():
    shape, scale, R, t = (0.6, 1.2), np.array([0.4, 0.3, 0.2]), _rot([0.2, 0.1, -0.4]), np.ones(3)
    verts, _ = sq.tessellate(shape, scale, R, t, 32, 64)
    assert np.abs(sq.radial_sdf(verts, shape, scale, R, t)).max() < 1e-9
    # Shrinking surface points towards the centre goes inside, growing goes outside.
    assert np.all(sq.radial_sdf(t + 0.9 * (verts - t), shape, scale, R, t) < 0)
    assert np.all(sq.radial_sdf(t + 1.1 * (verts - t), shape, scale, R, t) > 0)
    # The radial distance is |p| - r: along an axis it equals the Euclidean distance.
    x = t + R[:, 0] * 0.7
    assert sq.radial_sdf(x[None], shape, scale, R, t)[0] == pytest.approx(0.7 - 0.4)
    ins = sq.inside(verts * 0.0 + t + 0.5 * (verts - t), shape, scale, R, t)
    assert ins.all()


def test_finite_everywhere():
    pts = np.array([[0, 0, 0], [1e-300, 0, 0], [1e8, -1e8, 1e8], [0, 0, 1e-12], [3, 0, 0]], float)
    for shape in [(0.1, 0.1), (1.9, 0.1), (0.1, 1.9), (1.0, 1.0)]:
        for scale in [(1e-3, 1e-3, 1e-3), (1, 2, 3)]:
            phi, jac = sq.radial_sdf_jacobian(pts, shape, scale, np.eye(3), np.zeros(3))
            assert np.all(np.isfinite(phi)) and np.all(np.isfinite(jac))
    # At the centre the value is minus the radius along the (clamped) direction.
    c = sq.radial_sdf(np.zeros((1, 3)), (1, 1), (0.5, 0.5, 0.5), np.eye(3), np.zeros(3))
    assert c[0] == pytest.approx(-0.5)


def test_volume_and_rotation_invariance():
    assert sq.volume((1, 1), (1, 2, 3)) == pytest.approx(4 / 3 * np.pi * 6)
    assert sq.volume((0.1, 0.1), (1, 1, 1)) == pytest.approx(8.0, rel=0.03)
    rng = np.random.default_rng(0)
    x = rng.uniform(-1, 1, size=(500, 3))
    R = _rot([0.4, 0.9, -0.3])
    a = sq.radial_sdf(x, (0.5, 1.5), (0.3, 0.4, 0.5), np.eye(3), np.zeros(3))
    b = sq.radial_sdf(x @ R.T, (0.5, 1.5), (0.3, 0.4, 0.5), R, np.zeros(3))
    assert np.allclose(a, b)
    # Monte Carlo volume agrees with the closed form.
    y = rng.uniform(-0.5, 0.5, size=(200000, 3))
    frac = sq.inside(y, (0.5, 1.5), (0.3, 0.4, 0.5), R, np.zeros(3)).mean()
    assert frac == pytest.approx(sq.volume((0.5, 1.5), (0.3, 0.4, 0.5)), rel=0.03)


def test_tessellation_is_closed_and_outward():
    import open3d as o3d

    v, f = sq.tessellate((0.3, 0.7), (0.5, 0.4, 0.3), _rot([0.1, 0.2, 0.3]), np.zeros(3))
    m = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(v), o3d.utility.Vector3iVector(f))
    assert m.is_watertight()
    assert m.get_volume() > 0
    assert m.get_volume() == pytest.approx(sq.volume((0.3, 0.7), (0.5, 0.4, 0.3)), rel=0.06)
