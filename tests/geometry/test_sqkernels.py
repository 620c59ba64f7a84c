"""The compiled superquadric kernels against the numpy reference formulation."""

import os
import subprocess
import sys

import numba
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from lightsq.geometry import sqkernels
from lightsq.geometry import superquadric as sq
from lightsq.geometry.fit import Field, SQState
from lightsq.geometry.grid import Grid


def _cases(n=12):
    rng = np.random.default_rng(3)
    for k in range(n):
        shape = rng.uniform(sq.EPS_MIN, sq.EPS_MAX, 2)
        scale = rng.uniform(0.05, 0.6, 3)
        R = Rotation.random(random_state=k).as_matrix()
        t = rng.uniform(-0.3, 0.3, 3)
        pts = rng.uniform(-1, 1, (500, 3))
        pts[:3] = t                                   # the centre: 0 * inf in the naive form
        pts[3:6] = t + R[:, 0] * 1e-14                # next to it, on an axis
        yield shape, scale, R, t, pts


@pytest.mark.parametrize("case", list(_cases()), ids=lambda c: f"e{c[0][0]:.2f}")
def test_kernels_match_reference(case):
    shape, scale, R, t, pts = case
    np.testing.assert_allclose(sq.radial_sdf(pts, shape, scale, R, t),
                               sq.radial_sdf_numpy(pts, shape, scale, R, t), rtol=1e-12, atol=1e-14)
    phi1, J1 = sq.radial_sdf_jacobian(pts, shape, scale, R, t)
    phi0, J0 = sq.radial_sdf_jacobian_numpy(pts, shape, scale, R, t)
    np.testing.assert_allclose(phi1, phi0, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(J1, J0, rtol=1e-10, atol=1e-12)
    assert np.isfinite(J1).all()
    np.testing.assert_array_equal(sq.inside(pts, shape, scale, R, t),
                                  sq.log_implicit(sq.to_local(pts, R, t), shape, scale) <= 0)


def test_normal_equations_and_cost_match_the_jacobian():
    shape, scale, R, t, pts = next(_cases())
    state = SQState(shape.copy(), np.log(scale), R, t)
    rng = np.random.default_rng(0)
    tau = 0.3
    phi = sq.radial_sdf(pts, shape, scale, R, t)
    target = rng.uniform(-tau, tau, len(pts))
    lam = rng.uniform(0.01, 1.0, len(pts))
    res = np.clip(phi, -tau, tau) - target
    H, g, rows = sqkernels.normal_equations(pts, *state.kernel_args(), phi, res, lam, tau)
    band = np.abs(phi) < tau
    assert rows == band.sum() > 11
    J = sq.radial_sdf_jacobian_numpy(pts[band], shape, scale, R, t)[1]
    np.testing.assert_allclose(H, (J * lam[band, None]).T @ J, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(g, (J * lam[band, None]).T @ res[band], rtol=1e-9, atol=1e-12)
    phi2, cost = sqkernels.clamped_cost(pts, *state.kernel_args(), target, lam, tau)
    np.testing.assert_allclose(phi2, phi, rtol=1e-13)
    assert cost == pytest.approx(float(np.sum(lam * res * res)), rel=1e-12)


@pytest.mark.parametrize("shape", [[0.7, 1.3], [0.1, 0.1], [1.0, 1.0], [1.9, 1.9], [0.1, 1.9]])
@pytest.mark.parametrize("width", [0.03, 0.1])
def test_shell_is_the_filtered_box(shape, width):
    # The kernel skips voxels its cheap bounds put off the shell: the kept set must be
    # exactly the reference's, whatever the shape (boxes, ellipsoids, near-diamonds).
    grid = Grid(40)
    rng = np.random.default_rng(1)
    sdf = rng.normal(size=grid.shape).astype(np.float32)
    state = SQState(np.array(shape), np.log([0.3, 0.2, 0.4]),
                    Rotation.from_euler("xyz", [20, 30, 40], degrees=True).as_matrix(),
                    np.array([0.1, -0.05, 0.2]))
    field = Field(sdf, grid)
    pad = width + 0.05
    pts, phi, vals = field.shell(state, width, pad)
    from lightsq.geometry.fit import box_of
    ref_pts, ref_vals, _ = field.box(*box_of(state, pad))
    ref_phi = sq.radial_sdf_numpy(ref_pts, *state.params())
    keep = np.abs(ref_phi) < width
    assert 0 < keep.sum() < len(keep)
    np.testing.assert_array_equal(pts, ref_pts[keep])
    np.testing.assert_array_equal(vals, ref_vals[keep])
    np.testing.assert_allclose(phi, ref_phi[keep], rtol=1e-12, atol=1e-14)


def test_radial_bounds_hold_for_every_exponent():
    rng = np.random.default_rng(7)
    skipped = 0
    for k in range(40):
        e1, e2 = rng.uniform(sq.EPS_MIN, sq.EPS_MAX, 2)
        log_a = np.log(rng.uniform(0.05, 0.6, 3))
        R = Rotation.random(random_state=k).as_matrix()
        t = rng.uniform(-0.3, 0.3, 3)
        pts = rng.uniform(-1, 1, (300, 3))
        phi = sqkernels.radial_sdf(pts, e1, e2, log_a, R, t)
        c_hi = 2.0 ** (0.5 * (e1 + e2))
        for p, d in zip(pts, phi):
            lo, hi = sqkernels.radial_bounds(p[0], p[1], p[2], e1, e2, np.exp(-log_a),
                                              0.25 * c_hi, c_hi, R, t)
            assert lo - 1e-12 <= d <= hi + 1e-12
            skipped += hi < -0.05 or lo > 0.05
    assert skipped > 0.5 * 40 * 300          # the bounds do rule most points off a shell


def test_results_do_not_depend_on_the_threads():
    # In a process of its own with two threads (the suite's workers run kernels on one).
    env = {**os.environ, "NUMBA_NUM_THREADS": "2"}
    res = subprocess.run([sys.executable, __file__], env=env, capture_output=True, text=True,
                         timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    assert "threads agree" in res.stdout


def _compare_thread_counts():
    # Parallel loops write per point and sum in point order on one thread: with one or
    # two threads, and point by point below the parallel threshold, every bit agrees.
    shape, scale, R, t, _ = next(_cases())
    state = SQState(shape.copy(), np.log(scale), R, t)
    args = state.kernel_args()
    rng = np.random.default_rng(5)
    n = 8 * sqkernels.PARALLEL_MIN
    pts = t + rng.uniform(-0.7, 0.7, (n, 3))
    tau = 0.2
    target = rng.uniform(-tau, tau, n)
    lam = rng.uniform(0.01, 1.0, n)
    sdf = rng.normal(size=(48, 48, 48)).astype(np.float32)
    lo, hi = np.zeros(3, np.int64), np.full(3, 48, np.int64)

    def everything():
        phi = sqkernels.radial_sdf(pts, *args)
        res = np.clip(phi, -tau, tau) - target
        return (phi, sqkernels.log_implicit(pts, *args),
                *sqkernels.radial_sdf_jacobian(pts, *args),
                *sqkernels.normal_equations(pts, *args, phi, res, lam, tau)[:2],
                sqkernels.clamped_cost(pts, *args, target, lam, tau)[1],
                *sqkernels.shell(sdf, lo, hi, 2.0 / 48, *args, 0.05))

    assert numba.config.NUMBA_NUM_THREADS == 2
    numba.set_num_threads(1)
    one = everything()
    numba.set_num_threads(2)
    two = everything()
    assert len(two[-3]) > sqkernels.PARALLEL_MIN      # the shell has points to share out
    for a, b in zip(one, two):
        np.testing.assert_array_equal(a, b)
    # Below the threshold each point is computed on its own: chunks give the same values.
    small = sqkernels.PARALLEL_MIN // 2
    chunks = [sqkernels.radial_sdf(pts[i:i + small], *args) for i in range(0, n, small)]
    np.testing.assert_array_equal(np.concatenate(chunks), two[0])
    print("threads agree")


if __name__ == "__main__":
    _compare_thread_counts()
