"""The compiled fitting loop: it follows the EM + LM steps written out in numpy below, and
recovers a superquadric from its own SDF."""

import numpy as np
import pytest

from lightsq.geometry import sqkernels
from lightsq.geometry import superquadric as sq
from lightsq.geometry.fit import Field, FitConfig, SQState, fit_superquadric, moment_init
from lightsq.geometry.fitkernels import _solve
from lightsq.geometry.grid import Grid

GRID = Grid(40)


def _reference_fit(field: Field, init: SQState, cfg: FitConfig) -> SQState:
    """The loop of fit_superquadric step by step in numpy (the compiled one's reference)."""
    V = field.grid.voxel
    lo_log, hi_log = np.log(cfg.min_scale * V), np.log(cfg.max_scale)
    state = init.copy()
    state.log_a = np.clip(state.log_a, lo_log, hi_log)
    n = max(cfg.n_iter, 1)
    sigma2 = None
    decay = cfg.C * (1.0 - cfg.w) / cfg.w
    for it in range(n):
        frac = min(1.0, it / max(1.0, (2.0 / 3.0) * (n - 1)))
        tau = V * cfg.tau_start * (cfg.tau_end / cfg.tau_start) ** frac
        pts, phi, vals = field.shell(state, cfg.band * tau, cfg.band * tau + V)
        if len(pts) < 11:
            break
        target = np.clip(vals, -tau, tau)
        res = np.clip(phi, -tau, tau) - target
        if sigma2 is None:
            sigma2 = max(float(np.mean(res * res)), tau * tau)
        p = np.exp(-0.5 * res * res / sigma2)
        if cfg.normalized_pdf:
            p = p / np.sqrt(2.0 * np.pi * sigma2)
        lam = np.where(target < 0, p / (decay + p), 1.0)
        mu = 1e-2
        for _ in range(cfg.lm_steps):
            res = np.clip(phi, -tau, tau) - target
            cost0 = float(np.sum(lam * res * res))
            H, g, rows = sqkernels.normal_equations(pts, *state.kernel_args(), phi, res, lam, tau)
            if rows < 11:
                break
            diag = np.maximum(np.diag(H), max(1e-6 * np.diag(H).max(), 1e-12))
            moved = False
            for _ in range(4):                # (H + mu diag) is never singular here
                d = -np.linalg.solve(H + mu * np.diag(diag), g)
                cand = state.stepped(d, lo_log, hi_log)
                phi1, cost1 = sqkernels.clamped_cost(pts, *cand.kernel_args(), target, lam, tau)
                if cost1 < cost0:
                    state, mu, phi, moved = cand, max(mu / 3.0, 1e-6), phi1, True
                    break
                mu *= 4.0
            if not moved:
                break
        res = np.clip(phi, -tau, tau) - target
        sigma2 = max(float(np.sum(lam * res * res) / max(np.sum(lam), 1e-12)), tau * tau)
    return state


def _field(shape, scale, R, t) -> Field:
    phi = sq.radial_sdf(GRID.centers(), shape, scale, R, t).reshape(GRID.shape)
    return Field(phi.astype(np.float32), GRID)


def _turned(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


TRUE = [
    (np.array([0.3, 0.4]), np.array([0.5, 0.3, 0.2]), _turned(0.4), np.array([0.05, -0.1, 0.0])),
    (np.array([1.0, 1.0]), np.array([0.4, 0.3, 0.2]), np.eye(3), np.zeros(3)),
    (np.array([1.5, 0.6]), np.array([0.2, 0.45, 0.3]), _turned(-0.9), np.array([0.0, 0.1, -0.1])),
]


@pytest.mark.parametrize("true, cfg", [(t, FitConfig()) for t in TRUE]
                         + [(TRUE[0], FitConfig(normalized_pdf=True, lm_steps=3))])
def test_compiled_loop_follows_the_reference_and_recovers_the_shape(true, cfg):
    field = _field(*true)
    pts = GRID.centers()[field.sdf.reshape(-1) < 0]
    depth = float(-field.sdf.min())
    init = moment_init(pts, pts[np.argmin(field.sdf.reshape(-1)[field.sdf.reshape(-1) < 0])],
                       depth, GRID.voxel, reach=np.inf)
    fit = fit_superquadric(field, init, cfg)
    ref = _reference_fit(field, init, cfg)
    for a, b in zip(fit.params(), ref.params()):
        np.testing.assert_allclose(a, b, atol=1e-6)
    # the fit's shape matches the true one voxel for voxel, up to the surface's voxels
    got = sq.inside(GRID.centers(), *fit.params())
    want = sq.inside(GRID.centers(), *true)
    assert np.count_nonzero(got != want) <= 0.1 * np.count_nonzero(want)
    assert np.all(fit.eps >= sq.EPS_MIN) and np.all(fit.eps <= sq.EPS_MAX)


def test_solve_matches_lapack_and_reports_a_singular_matrix():
    rng = np.random.default_rng(1)
    A = rng.normal(size=(11, 11))
    b = rng.normal(size=11)
    x, ok = _solve(A, b)
    assert ok
    np.testing.assert_allclose(x, np.linalg.solve(A, b), rtol=1e-9, atol=1e-12)
    A[:, 3] = 0.0
    assert not _solve(A, b)[1]
