"""Compiled kernels of the superquadric's radial SDF (Eq. 4), its Jacobian and the fit's
shell gather.

They compute, point by point, exactly what the numpy reference in
:mod:`lightsq.geometry.superquadric` computes array by array (the same log-space
formulation; the tests compare the two): the fitting loop evaluates the radial SDF on
~10^7 points per mesh, where numpy's temporaries cost ~170 ns a point and a fused loop
~30 ns. Compiled once per machine and cached next to this module (``cache=True``).

Point loops of :data:`PARALLEL_MIN` points or more run on all threads (``prange``): each
point's value is computed as alone, and sums (the normal equations, the cost) are taken
afterwards in point order on one thread, so every result is bit for bit the one-thread
result.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

_TINY = 1e-12
#: Below this many points a loop runs on one thread: a parallel launch costs about as much
#: as ~1,000 radial distances (measured on the fits of a generated mesh, 2 cores).
PARALLEL_MIN = 1024


@njit(cache=True, inline="always")
def _logaddexp(x, y):
    m = max(x, y)
    return m + math.log1p(math.exp(-abs(x - y)))


@njit(cache=True, inline="always")
def _local(x, y, z, R, t):
    dx, dy, dz = x - t[0], y - t[1], z - t[2]
    return (dx * R[0, 0] + dy * R[1, 0] + dz * R[2, 0],
            dx * R[0, 1] + dy * R[1, 1] + dz * R[2, 1],
            dx * R[0, 2] + dy * R[1, 2] + dz * R[2, 2])


@njit(cache=True, inline="always")
def _terms(px, py, pz, e1, e2, lax, lay, laz):
    """``(ln|p|, A, B, C, Q, T, L, |p|)`` of the reference's ``_log_terms``."""
    ax_, ay_, az_ = max(abs(px), _TINY), max(abs(py), _TINY), max(abs(pz), _TINY)
    l0, l1, l2 = math.log(ax_), math.log(ay_), math.log(az_)
    A = (2.0 / e2) * (l0 - lax)
    B = (2.0 / e2) * (l1 - lay)
    C = (2.0 / e1) * (l2 - laz)
    Q = _logaddexp(A, B)
    T = (e2 / e1) * Q
    L = _logaddexp(T, C)
    norm = math.sqrt(ax_ * ax_ + ay_ * ay_ + az_ * az_)
    return l0, l1, l2, A, B, C, Q, T, L, norm


@njit(cache=True, inline="always")
def point_radial_sdf(x, y, z, e1, e2, log_a, R, t):
    """Radial SDF (Eq. 4) of one world point."""
    px, py, pz = _local(x, y, z, R, t)
    L, norm = _terms(px, py, pz, e1, e2, log_a[0], log_a[1], log_a[2])[8:]
    return norm - norm * math.exp(-0.5 * e1 * L)


@njit(cache=True, parallel=True)
def _radial_sdf_into(points, e1, e2, log_a, R, t, out):
    for i in prange(points.shape[0]):
        out[i] = point_radial_sdf(points[i, 0], points[i, 1], points[i, 2], e1, e2, log_a, R, t)


@njit(cache=True)
def radial_sdf(points, e1, e2, log_a, R, t):
    """Radial SDF (Eq. 4) of world points ``(n, 3)`` -> ``(n,)`` float64."""
    n = points.shape[0]
    out = np.empty(n)
    if n >= PARALLEL_MIN:
        _radial_sdf_into(points, e1, e2, log_a, R, t, out)
    else:
        for i in range(n):
            out[i] = point_radial_sdf(points[i, 0], points[i, 1], points[i, 2], e1, e2, log_a,
                                      R, t)
    return out


@njit(cache=True, inline="always")
def _point_log_implicit(x, y, z, e1, e2, log_a, R, t):
    px, py, pz = _local(x, y, z, R, t)
    return _terms(px, py, pz, e1, e2, log_a[0], log_a[1], log_a[2])[8]


@njit(cache=True, parallel=True)
def _log_implicit_into(points, e1, e2, log_a, R, t, out):
    for i in prange(points.shape[0]):
        out[i] = _point_log_implicit(points[i, 0], points[i, 1], points[i, 2], e1, e2, log_a, R, t)


@njit(cache=True)
def log_implicit(points, e1, e2, log_a, R, t):
    """``ln f`` (Eq. 3) at world points ``(n, 3)`` -> ``(n,)``; ``<= 0`` inside."""
    n = points.shape[0]
    out = np.empty(n)
    if n >= PARALLEL_MIN:
        _log_implicit_into(points, e1, e2, log_a, R, t, out)
    else:
        for i in range(n):
            out[i] = _point_log_implicit(points[i, 0], points[i, 1], points[i, 2], e1, e2, log_a,
                                         R, t)
    return out


@njit(cache=True, inline="always")
def _jacobian_row(x, y, z, e1, e2, log_a, R, t, row):
    """Radial SDF at one world point; its Jacobian row written into ``row`` (11,)."""
    px, py, pz = _local(x, y, z, R, t)
    l0, l1, l2, A, B, C, Q, T, L, norm = _terms(px, py, pz, e1, e2, log_a[0], log_a[1], log_a[2])
    r = norm * math.exp(-0.5 * e1 * L)
    sT = math.exp(T - L)
    sC = math.exp(C - L)
    qA = math.exp(A - Q)
    qB = math.exp(B - Q)
    row[0] = 0.5 * r * (L - sT * T - sC * C)
    row[1] = 0.5 * r * sT * (Q - qA * A - qB * B)
    row[2] = -r * sT * qA
    row[3] = -r * sT * qB
    row[4] = -r * sC
    g0 = math.exp(T - L + A - Q - l0)
    g1 = math.exp(T - L + B - Q - l1)
    g2 = math.exp(C - L - l2)
    if px < 0:
        g0 = -g0
    if py < 0:
        g1 = -g1
    if pz < 0:
        g2 = -g2
    # The reference divides by the norm of the clamped-to-TINY coordinates, as here.
    inv = 1.0 / norm
    q0 = px * inv - r * (px * inv * inv - g0)
    q1 = py * inv - r * (py * inv * inv - g1)
    q2 = pz * inv - r * (pz * inv * inv - g2)
    row[5] = q1 * pz - q2 * py
    row[6] = q2 * px - q0 * pz
    row[7] = q0 * py - q1 * px
    for k in range(3):
        row[8 + k] = -(q0 * R[k, 0] + q1 * R[k, 1] + q2 * R[k, 2])
    return norm - r


@njit(cache=True, parallel=True)
def _jacobian_rows(points, rows, e1, e2, log_a, R, t, phi, jac):
    """Radial SDF and Jacobian row of the points ``rows`` into ``phi[k]``, ``jac[k]``."""
    for k in prange(rows.shape[0]):
        i = rows[k]
        phi[k] = _jacobian_row(points[i, 0], points[i, 1], points[i, 2], e1, e2, log_a, R, t,
                               jac[k])


@njit(cache=True)
def _jacobian_of(points, rows, e1, e2, log_a, R, t):
    m = rows.shape[0]
    phi = np.empty(m)
    jac = np.empty((m, 11))
    if m >= PARALLEL_MIN:
        _jacobian_rows(points, rows, e1, e2, log_a, R, t, phi, jac)
    else:
        for k in range(m):
            i = rows[k]
            phi[k] = _jacobian_row(points[i, 0], points[i, 1], points[i, 2], e1, e2, log_a, R,
                                   t, jac[k])
    return phi, jac


@njit(cache=True)
def radial_sdf_jacobian(points, e1, e2, log_a, R, t):
    """Radial SDF and its ``(n, 11)`` Jacobian, columns as ``superquadric.JAC_PARAMS``."""
    return _jacobian_of(points, np.arange(points.shape[0]), e1, e2, log_a, R, t)


@njit(cache=True, inline="always")
def bound_constants(e1, e2):
    """``(c_lo, c_hi, bounded)`` of :func:`radial_bounds` for these exponents; ``bounded``:
    whether the bounds hold (both exponents up to 2: the norms are p-norms, ``p >= 1``)."""
    c_hi = 2.0 ** (0.5 * (e1 + e2))
    return 0.25 * c_hi, c_hi, e1 <= 2.0 and e2 <= 2.0


@njit(cache=True, inline="always")
def radial_bounds(x, y, z, e1, e2, inv_a, c_lo, c_hi, R, t):
    """Lower and upper bounds of the radial SDF at one world point, without logarithms.

    With ``q_i = |p_i| / a_i`` the radial SDF is ``|p| (1 - 1 / N(q))``, where ``N`` is
    the nested norm ``|| (||(q_x, q_y)||_{2/e2}, q_z) ||_{2/e1}``. For exponents up to 2
    both norms are p-norms with ``p >= 1``, so ``max(||q||_inf, c_lo ||q||_1) <= N <=
    min(||q||_1, c_hi ||q||_inf)`` with ``c_hi = 2^((e1+e2)/2)`` and ``c_lo = c_hi / 4``.
    Coordinates are clamped as :func:`_terms` clamps them. Returns ``(-inf, inf)`` at the
    centre itself.
    """
    px, py, pz = _local(x, y, z, R, t)
    ax_, ay_, az_ = max(abs(px), _TINY), max(abs(py), _TINY), max(abs(pz), _TINY)
    qx, qy, qz = ax_ * inv_a[0], ay_ * inv_a[1], az_ * inv_a[2]
    n_inf = max(qx, max(qy, qz))
    n_1 = qx + qy + qz
    lo_n = max(n_inf, c_lo * n_1)
    hi_n = min(n_1, c_hi * n_inf)
    if not lo_n > 0.0:
        return -math.inf, math.inf
    norm = math.sqrt(ax_ * ax_ + ay_ * ay_ + az_ * az_)
    return norm - norm / lo_n, norm - norm / hi_n


@njit(cache=True)
def index_box(lo_point, hi_point, voxel, resolution):
    """``Grid.index_box(lo_point, hi_point)``, compiled: ``[lo, hi)`` (int64 ``(3,)`` each)
    of the voxels whose centres may lie in the point box."""
    lo = np.empty(3, np.int64)
    hi = np.empty(3, np.int64)
    for d in range(3):
        a = int(math.floor((lo_point[d] + 1.0) / voxel - 0.5))
        b = int(math.ceil((hi_point[d] + 1.0) / voxel - 0.5)) + 1
        lo[d] = min(max(a, 0), resolution)
        hi[d] = min(max(b, 0), resolution)
    return lo, hi


@njit(cache=True, parallel=True)
def _shell_lines(sdf, lo, hi, voxel, e1, e2, log_a, R, t, width, pts, phi, vals, count):
    """:func:`shell` line by line (``(x, y)`` of the box): line ``l`` writes its voxels
    from ``l * nz`` on and their number into ``count[l]``."""
    ny, nz = hi[1] - lo[1], hi[2] - lo[2]
    inv_a = np.exp(-log_a)
    c_lo, c_hi, bounded = bound_constants(e1, e2)
    margin = width * (1.0 + 1e-7) + 1e-12
    for line in prange(count.shape[0]):
        i, j = lo[0] + line // ny, lo[1] + line % ny
        x, y = -1.0 + voxel * (i + 0.5), -1.0 + voxel * (j + 0.5)
        m = line * nz
        for k in range(lo[2], hi[2]):
            z = -1.0 + voxel * (k + 0.5)
            if bounded:
                below, above = radial_bounds(x, y, z, e1, e2, inv_a, c_lo, c_hi, R, t)
                if above < -margin or below > margin:
                    continue
            d = point_radial_sdf(x, y, z, e1, e2, log_a, R, t)
            if abs(d) < width:
                pts[m, 0], pts[m, 1], pts[m, 2] = x, y, z
                phi[m] = d
                vals[m] = sdf[i, j, k]
                m += 1
        count[line] = m - line * nz


@njit(cache=True)
def shell(sdf, lo, hi, voxel, e1, e2, log_a, R, t, width):
    """The voxels of the index box ``[lo, hi)`` with ``|phi| < width``, in one pass.

    Returns their centres ``(m, 3)``, radial SDF ``(m,)`` and target values ``(m,)``
    (float64), in the box's C order, as the reference's gather-then-filter gives them.
    Voxels whose cheap bounds (:func:`radial_bounds`) put them clearly off the shell are
    skipped before the exact, logarithm-heavy distance: most of a box deep inside or
    beyond the primitive. The margin (``1e-7`` relative) dwarfs the rounding of either.
    The box's lines are gathered in parallel, then packed in order.
    """
    nx, ny, nz = hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]
    if nx <= 0 or ny <= 0 or nz <= 0:
        return np.empty((0, 3)), np.empty(0), np.empty(0)
    cap = nx * ny * nz
    pts = np.empty((cap, 3))
    phi = np.empty(cap)
    vals = np.empty(cap)
    count = np.empty(nx * ny, np.int64)
    _shell_lines(sdf, lo, hi, voxel, e1, e2, log_a, R, t, width, pts, phi, vals, count)
    m = 0
    for line in range(nx * ny):
        for q in range(line * nz, line * nz + count[line]):
            pts[m, 0], pts[m, 1], pts[m, 2] = pts[q, 0], pts[q, 1], pts[q, 2]
            phi[m] = phi[q]
            vals[m] = vals[q]
            m += 1
    return pts[:m], phi[:m], vals[:m]


@njit(cache=True)
def normal_equations(points, e1, e2, log_a, R, t, phi, res, lam, tau):
    """Gauss-Newton system of the weighted clamped residual.

    Over the points with ``|phi| < tau`` (outside, the clamped model has no gradient),
    ``H = J^T diag(lam) J`` and ``g = J^T (lam res)``, with ``J`` the rows of
    :func:`radial_sdf_jacobian` (computed in parallel, summed in point order). Returns
    ``H (11, 11)``, ``g (11,)`` and the row count.
    """
    n = points.shape[0]
    rows = np.empty(n, np.int64)
    m = 0
    for i in range(n):
        if abs(phi[i]) < tau:
            rows[m] = i
            m += 1
    rows = rows[:m]
    _, J = _jacobian_of(points, rows, e1, e2, log_a, R, t)
    H = np.zeros((11, 11))
    g = np.zeros(11)
    for k in range(m):
        i = rows[k]
        w = lam[i]
        for a in range(11):
            wa = w * J[k, a]
            g[a] += wa * res[i]
            for b in range(a, 11):
                H[a, b] += wa * J[k, b]
    for a in range(11):
        for b in range(a):
            H[a, b] = H[b, a]
    return H, g, m


@njit(cache=True)
def clamped_cost(points, e1, e2, log_a, R, t, target, lam, tau):
    """``phi`` at the points and ``sum lam (clip(phi, -tau, tau) - target)^2``."""
    phi = radial_sdf(points, e1, e2, log_a, R, t)
    cost = 0.0
    for i in range(phi.shape[0]):
        r = min(max(phi[i], -tau), tau) - target[i]
        cost += lam[i] * r * r
    return phi, cost
