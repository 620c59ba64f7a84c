"""The compiled EM + Levenberg-Marquardt loop of :func:`lightsq.geometry.fit.fit_superquadric`.

One call runs a whole fit: the shell gather, the weights of Eq. (5), the damped
Gauss-Newton steps and the ``sigma^2`` update, step for step as the module
:mod:`lightsq.geometry.fit` describes them. Written out in Python, the loop spent more
time between the kernels of :mod:`lightsq.geometry.sqkernels` (the 11 x 11 solve, the
rotation update's SVD, clipping and copies, ~40 small numpy calls per step) than in them.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .sqkernels import clamped_cost, index_box, normal_equations, shell
from .superquadric import EPS_MAX, EPS_MIN

_DAMP_FLOOR = 1e-6                 # of the largest diagonal entry (see fit_loop)


@njit(cache=True)
def _solve(A, b):
    """``A x = b`` by Gaussian elimination with partial pivoting; ``(x, ok)``, ``ok``
    False where a pivot is exactly zero (LAPACK's singular case)."""
    n = b.shape[0]
    M = A.copy()
    x = b.copy()
    for c in range(n):
        p = c
        for r in range(c + 1, n):
            if abs(M[r, c]) > abs(M[p, c]):
                p = r
        if M[p, c] == 0.0:
            return x, False
        if p != c:
            for k in range(n):
                M[c, k], M[p, k] = M[p, k], M[c, k]
            x[c], x[p] = x[p], x[c]
        for r in range(c + 1, n):
            f = M[r, c] / M[c, c]
            if f != 0.0:
                for k in range(c, n):
                    M[r, k] -= f * M[c, k]
                x[r] -= f * x[c]
    for c in range(n - 1, -1, -1):
        s = x[c]
        for k in range(c + 1, n):
            s -= M[c, k] * x[k]
        x[c] = s / M[c, c]
    return x, True


@njit(cache=True)
def _turn(R, w):
    """``superquadric.rotation_from_increment``: ``R expm([w]x)`` by Rodrigues' formula,
    re-orthonormalised by the SVD."""
    theta = math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    if theta < 1e-14:
        return R.copy()
    k0, k1, k2 = w[0] / theta, w[1] / theta, w[2] / theta
    K = np.array([[0.0, -k2, k1], [k2, 0.0, -k0], [-k1, k0, 0.0]])
    dR = np.eye(3) + math.sin(theta) * K + (1.0 - math.cos(theta)) * (K @ K)
    u, _, vt = np.linalg.svd(R @ dR)
    out = u @ vt
    if np.linalg.det(out) < 0:
        for r in range(3):
            u[r, 2] = -u[r, 2]
        out = u @ vt
    return out


@njit(cache=True)
def _clipped_residual(phi, target, tau):
    res = np.empty(phi.shape[0])
    for i in range(phi.shape[0]):
        res[i] = min(max(phi[i], -tau), tau) - target[i]
    return res


@njit(cache=True)
def fit_loop(sdf, voxel, resolution, eps, log_a, R, t, n_iter, lm_steps, tau_start,
             tau_end, band, lo_log, hi_log, w, C, normalized_pdf, tries=4):
    """Fit one superquadric from ``(eps, log_a, R, t)``; returns the fitted four.

    ``sdf`` is the target on the grid (``Field.sdf``); the other arguments are
    :class:`~lightsq.geometry.fit.FitConfig`'s, with ``lo_log, hi_log`` the log-scale
    bounds.
    """
    e = eps.copy()
    la = np.empty(3)
    for d in range(3):
        la[d] = min(max(log_a[d], lo_log), hi_log)
    R = R.copy()
    t = t.copy()
    n = max(n_iter, 1)
    sigma2 = -1.0
    decay = C * (1.0 - w) / w
    half = np.empty(3)
    for it in range(n):
        # Geometric anneal of the fit truncation, reaching tau_end at 2/3 of the iterations.
        frac = min(1.0, it / max(1.0, (2.0 / 3.0) * (n - 1)))
        tau = voxel * tau_start * (tau_end / tau_start) ** frac
        pad = band * tau + voxel
        for d in range(3):
            half[d] = (abs(R[d, 0]) * math.exp(la[0]) + abs(R[d, 1]) * math.exp(la[1])
                       + abs(R[d, 2]) * math.exp(la[2])) + pad
        lo, hi = index_box(t - half, t + half, voxel, resolution)
        pts, phi, vals = shell(sdf, lo, hi, voxel, e[0], e[1], la, R, t, band * tau)
        m = pts.shape[0]
        if m < 11:
            break
        target = np.empty(m)
        for i in range(m):
            target[i] = min(max(vals[i], -tau), tau)
        res = _clipped_residual(phi, target, tau)
        if sigma2 < 0.0:
            sigma2 = max(np.mean(res * res), tau * tau)
        # Eq. (5): P / ([target < 0] C (1 - w)/w + P); exterior voxels get weight 1.
        lam = np.ones(m)
        for i in range(m):
            if target[i] < 0:
                p = math.exp(-0.5 * res[i] * res[i] / sigma2)
                if normalized_pdf:
                    p = p / math.sqrt(2.0 * math.pi * sigma2)
                lam[i] = p / (decay + p)
        mu = 1e-2
        for _ in range(lm_steps):
            # one damped Gauss-Newton step on the clamped residual (res is phi's)
            cost0 = np.sum(lam * res * res)
            H, g, rows = normal_equations(pts, e[0], e[1], la, R, t, phi, res, lam, tau)
            if rows < 11:
                break
            # Marquardt's scaling, floored at a millionth of the largest entry: a direction
            # the residuals do not see (a turn about a round part's axis) gets no step
            # instead of one the rounding of a near-singular solve makes up.
            diag = np.diag(H).copy()
            floor = max(_DAMP_FLOOR * diag.max(), 1e-12)
            for a in range(11):
                diag[a] = max(diag[a], floor)
            moved = False
            for _ in range(tries):
                A = H.copy()
                for a in range(11):
                    A[a, a] += mu * diag[a]
                x, ok = _solve(A, g)
                if not ok:
                    mu *= 10.0
                    continue
                e1 = np.empty(2)
                for a in range(2):
                    e1[a] = min(max(e[a] - x[a], EPS_MIN), EPS_MAX)
                la1 = np.empty(3)
                for a in range(3):
                    la1[a] = min(max(la[a] - x[2 + a], lo_log), hi_log)
                R1 = _turn(R, -x[5:8])
                t1 = t - x[8:11]
                phi1, cost1 = clamped_cost(pts, e1[0], e1[1], la1, R1, t1, target, lam, tau)
                if cost1 < cost0:
                    e, la, R, t, phi = e1, la1, R1, t1, phi1
                    res = _clipped_residual(phi, target, tau)
                    mu = max(mu / 3.0, 1e-6)
                    moved = True
                    break
                mu *= 4.0
            if not moved:
                break
        # Closed-form sigma^2 with the tau^2 floor (Appendix).
        sigma2 = max(np.sum(lam * res * res) / max(np.sum(lam), 1e-12), tau * tau)
    return e, la, R, t
