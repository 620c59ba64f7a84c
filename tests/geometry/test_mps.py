"""Marching-Primitives baseline (lightsq.geometry.mps) on small analytic SDFs."""

from __future__ import annotations

import numpy as np
import pytest

from lightsq.geometry.grid import Grid
from lightsq.geometry.mps import marching_primitives
from lightsq.geometry.mps_fit import (
    SQ,
    _Problem,
    inlier_weight,
    lm_steps,
    switch_candidates,
)
from lightsq.geometry.superquadric import inside, radial_sdf, rotation_from_increment

GRID = Grid(40)
V = GRID.voxel
P = GRID.centers()


def sphere_sdf(center, radius):
    return np.linalg.norm(P - np.asarray(center), axis=1) - radius


def box_sdf(half, rotation=np.eye(3), center=np.zeros(3)):
    q = np.abs((P - center) @ rotation) - half
    return np.linalg.norm(np.maximum(q, 0), axis=1) + np.minimum(q.max(axis=1), 0)


def run(sdf, **kw):
    return marching_primitives(sdf.reshape(GRID.shape), GRID, **kw)


def union_count(prims):
    cnt = np.zeros(len(P), dtype=int)
    for p in prims:
        cnt += inside(P, *p)
    return cnt


def largest(prims):
    return max(prims, key=lambda p: float(np.prod(p[1])))


def test_sphere_recovered():
    c, r = np.array([0.05, -0.1, 0.0]), 0.5
    prims = run(sphere_sdf(c, r))
    assert 1 <= len(prims) <= 2
    shape, scale, rot, t = largest(prims)
    assert np.all(np.abs(scale - r) < 1.5 * V)
    assert np.linalg.norm(t - c) < V
    assert np.all(np.abs(shape - 1.0) < 0.25)
    assert np.allclose(rot.T @ rot, np.eye(3), atol=1e-9)


def test_rotated_superquadric_recovered():
    rot = rotation_from_increment(np.eye(3), np.array([0.4, -0.3, 0.8]))
    shape, scale, t0 = np.array([0.6, 0.8]), np.array([0.6, 0.35, 0.25]), np.array([0.05, -0.05, 0.1])
    prims = run(radial_sdf(P, shape, scale, rot, t0))
    q = largest(prims)
    assert np.linalg.norm(q[3] - t0) < V
    # Axes may come back permuted; compare sorted scales and the occupied voxels.
    assert np.all(np.abs(np.sort(q[1]) - np.sort(scale)) < 1.5 * V)
    a, b = inside(P, *q), inside(P, shape, scale, rot, t0)
    assert (a & b).sum() / (a | b).sum() > 0.9


def test_two_disjoint_spheres():
    c1, c2 = np.array([-0.45, 0.0, 0.0]), np.array([0.45, 0.1, 0.0])
    prims = run(np.minimum(sphere_sdf(c1, 0.3), sphere_sdf(c2, 0.35)))
    assert len(prims) >= 2
    for c, r in ((c1, 0.3), (c2, 0.35)):
        d = [np.linalg.norm(p[3] - c) for p in prims]
        best = prims[int(np.argmin(d))]
        assert min(d) < V
        assert np.all(np.abs(best[1] - r) < 1.5 * V)


def test_rotated_box_covered():
    rot = rotation_from_increment(np.eye(3), np.array([0.3, -0.5, 0.7]))
    sdf = box_sdf(np.array([0.55, 0.35, 0.25]), rot)
    prims = run(sdf)
    cnt = union_count(prims)
    interior = sdf < 0
    assert ((cnt > 0) & interior).sum() / interior.sum() >= 0.9
    assert ((cnt > 0) & interior).sum() / (cnt > 0).sum() >= 0.8


def test_primitives_overlap_without_carving():
    sdf = np.minimum(
        box_sdf(np.array([0.6, 0.15, 0.15]), center=np.array([0.0, -0.4, 0.0])),
        box_sdf(np.array([0.15, 0.5, 0.15]), center=np.array([-0.45, 0.0, 0.0])),
    )
    prims = run(sdf)
    cnt = union_count(prims)
    assert len(prims) >= 2
    assert ((cnt > 0) & (sdf < 0)).sum() / (sdf < 0).sum() >= 0.9
    assert cnt.max() >= 2  # the second bar's primitive runs into the first one's


def test_deterministic():
    rot = rotation_from_increment(np.eye(3), np.array([0.3, -0.5, 0.7]))
    sdf = box_sdf(np.array([0.55, 0.35, 0.25]), rot)
    a, b = run(sdf, seed=0), run(sdf, seed=0)
    assert len(a) == len(b) > 0
    for pa, pb in zip(a, b):
        for xa, xb in zip(pa, pb):
            assert np.array_equal(xa, xb)


def test_only_the_truncated_sdf_matters():
    sdf = sphere_sdf([0.0, 0.1, 0.0], 0.45)
    T = 1.2 * V
    far = np.where(np.abs(sdf) > T, 3.0 * sdf, sdf)
    a, b = run(sdf), run(far)
    assert len(a) == len(b)
    for pa, pb in zip(a, b):
        for xa, xb in zip(pa, pb):
            assert np.array_equal(xa, xb)


def test_max_primitives_and_input_checks():
    sdf = np.minimum(sphere_sdf([-0.45, 0, 0], 0.3), sphere_sdf([0.45, 0.1, 0], 0.35))
    assert len(run(sdf, max_primitives=1)) == 1
    with pytest.raises(ValueError):
        marching_primitives(np.zeros((10, 10, 10)), GRID)
    with pytest.raises(ValueError):
        marching_primitives(np.full(GRID.shape, np.nan), GRID)


def test_switch_candidates():
    rot = rotation_from_increment(np.eye(3), np.array([0.2, 0.5, -0.4]))
    t = np.array([0.1, 0.0, -0.1])
    pts = np.random.default_rng(0).normal(scale=0.4, size=(500, 3)) + t
    # Equal exponents: the axis permutations are the same solid.
    sq = SQ(np.array([0.6, 0.6]), np.array([0.5, 0.3, 0.2]), rot, t)
    cands = switch_candidates(sq)
    assert len(cands) == 2  # no two scales within 20 %
    for c in cands:
        assert np.allclose(c.sdf(pts), sq.sdf(pts), atol=1e-9)
        assert np.isclose(np.linalg.det(c.rotation), 1.0)
    # A circular section rotated by 45 degrees is the same solid (dual factor 1 at e2 = 1).
    sq = SQ(np.array([0.7, 1.0]), np.array([0.3, 0.3, 0.5]), rot, t)
    dual = switch_candidates(sq)[2]
    assert np.allclose(dual.shape, [0.7, 1.0]) and np.allclose(dual.scale, [0.3, 0.3, 0.5])
    assert np.allclose(dual.sdf(pts), sq.sdf(pts), atol=1e-9)
    # A square section becomes a diamond with sqrt(2)-ish larger half-diagonals.
    sq = SQ(np.array([0.7, 0.1]), np.array([0.3, 0.3, 0.5]), rot, t)
    dual = switch_candidates(sq)[2]
    assert np.isclose(dual.shape[1], 1.9)
    assert np.allclose(dual.scale[:2], ((1 - np.sqrt(2)) * 0.1 + np.sqrt(2)) * 0.3)
    a, b = dual.sdf(pts) <= 0, sq.sdf(pts) <= 0
    assert (a & b).sum() / (a | b).sum() > 0.85


def test_inlier_weight():
    T, sigma2, w = 0.06, 0.001, 0.99
    target = np.array([0.02, 0.0, -0.03, -0.03])
    phi = np.array([0.5, 0.0, -0.03, 0.03])
    wt = inlier_weight(target, phi, sigma2, w, T)
    c = w / ((1 - w) * (2 * np.pi * sigma2) ** -0.5 * T)
    assert wt[0] == 1.0 and wt[1] == 1.0  # not inside the shape
    assert np.isclose(wt[2], 1 / (1 + c))
    p = np.exp(-(0.06**2) / (2 * sigma2))
    assert np.isclose(wt[3], p / (p + c))


def test_lm_converges_on_band_residual():
    truth = SQ(np.array([0.5, 1.2]), np.array([0.4, 0.3, 0.2]),
               rotation_from_increment(np.eye(3), np.array([0.1, 0.2, 0.3])), np.zeros(3))
    T = 0.05
    phi = truth.sdf(P)
    band = np.abs(phi) < 3 * T
    prob = _Problem(P[band], np.clip(phi[band], -T, T), np.ones(band.sum()), T)
    start = SQ(np.array([0.7, 1.0]), np.array([0.36, 0.33, 0.18]), np.eye(3), np.full(3, 0.02))
    x, c, _ = lm_steps(prob.normal, prob.cost, lambda s, d: s.retract(d), start, 40, 1e-2)
    assert c < 1e-3 * prob.cost(start)
    assert np.allclose(x.scale, truth.scale, atol=0.1 * V)
    assert np.allclose(x.translation, truth.translation, atol=0.1 * V)
