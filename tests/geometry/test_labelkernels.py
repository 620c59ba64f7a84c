"""The compiled cut against two ``ndimage.label`` calls, a numpy gluing pass and
``ndimage.find_objects`` (the reference below)."""

import numpy as np
import pytest
from scipy import ndimage

from lightsq.geometry.labelkernels import cut_pieces, interior_components

_FULL = np.ones((3, 3, 3), bool)


def _reference(m, cut, min_voxels):
    lab = np.zeros(m.shape, np.int32)
    neg, nn = ndimage.label(m[:cut], structure=_FULL)
    pos, npos = ndimage.label(m[cut:], structure=_FULL)
    lab[:cut], lab[cut:] = neg, np.where(pos > 0, pos + nn, 0)
    return _glue(lab, cut, nn + npos, min_voxels)


def _glue(lab: np.ndarray, cut: int, n: int, min_voxels: int) -> np.ndarray:
    """Merge pieces under ``min_voxels`` into their largest neighbour across the cut.

    Parameters
    ----------
    lab : (a, b, c) int32
        Piece labels 1..n (0 outside), the cut between rows ``cut - 1`` and ``cut`` of axis 0.

    Returns
    -------
    (a, b, c) int32, labels 1..n with merged labels emptied (holes in the numbering).
    """
    size = np.bincount(lab.ravel(), minlength=n + 1)
    small = [t for t in range(1, n + 1) if size[t] < min_voxels]
    if not small:
        return lab
    f0, f1 = lab[cut - 1], lab[cut]                    # the two faces of the cut
    B, C = f0.shape
    is_small = np.zeros(n + 1, bool)
    is_small[small] = True
    pairs = []
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            a = f0[max(di, 0):B + min(di, 0), max(dj, 0):C + min(dj, 0)]
            b = f1[max(-di, 0):B + min(-di, 0), max(-dj, 0):C + min(-dj, 0)]
            ok = (a > 0) & (b > 0) & (is_small[a] | is_small[b])   # the pairs used below
            pairs.append(np.stack([a[ok], b[ok]], 1))
    pairs = np.unique(np.concatenate(pairs), axis=0)
    target = np.arange(n + 1)
    for t in small:
        nb = np.concatenate([pairs[pairs[:, 0] == t, 1], pairs[pairs[:, 1] == t, 0]])
        if len(nb):
            target[t] = max(nb.tolist(), key=lambda q: (size[q], -q))
    for _ in range(int(np.log2(n + 1)) + 1):             # follow chains of small pieces
        target = target[target]
    return target[lab].astype(np.int32)



def _blobs(rng, shape, share):
    """A random mask smoothed into blobs, so that cuts leave pieces of every size."""
    noise = ndimage.uniform_filter(rng.random(shape), 3)
    return noise > np.quantile(noise, 1.0 - share)


@pytest.mark.parametrize("seed", range(6))
def test_pieces_match_the_reference(seed):
    rng = np.random.default_rng(seed)
    for _ in range(40):
        shape = tuple(int(v) for v in rng.integers(4, 18, 3))
        m = _blobs(rng, shape, rng.uniform(0.2, 0.6))
        cut = int(rng.integers(1, shape[0]))
        min_voxels = int(rng.choice([1, 5, 20, 60]))
        want = _reference(m, cut, min_voxels)
        lab, size, box = cut_pieces(m, cut, min_voxels)
        np.testing.assert_array_equal(lab, want)
        np.testing.assert_array_equal(size[1:], np.bincount(want.ravel(), minlength=len(size))[1:])
        for i, sl in enumerate(ndimage.find_objects(want), start=1):
            if sl is None:
                assert size[i] == 0
            else:
                assert tuple(box[i]) == tuple(s.start for s in sl) + tuple(s.stop for s in sl)


def test_a_cut_view_of_another_axis_is_read_as_given():
    rng = np.random.default_rng(7)
    m = _blobs(rng, (9, 12, 15), 0.4)
    view = np.moveaxis(m, 2, 0)                    # what the split passes: not contiguous
    lab, _, _ = cut_pieces(view, 6, 10)
    np.testing.assert_array_equal(lab, _reference(np.ascontiguousarray(view), 6, 10))


def test_nothing_joins_across_the_cut():
    m = np.ones((6, 5, 5), bool)
    lab, size, _ = cut_pieces(m, 2, 1)
    assert set(np.unique(lab[:2])) == {1} and set(np.unique(lab[2:])) == {2}
    assert size.tolist() == [0, 50, 100]
    # under min_voxels, the near side is glued to the far one
    lab, size, _ = cut_pieces(m, 2, 60)
    assert size.tolist() == [0, 0, 150] and (lab == 2).all()


@pytest.mark.parametrize("seed", range(3))
def test_interior_components_match_scipy(seed):
    rng = np.random.default_rng(seed)
    carved = (ndimage.uniform_filter(rng.random((30, 26, 22)), 3) - 0.52).astype(np.float32)
    carved[:4] = carved[:, :3] = 1.0                      # an empty margin: the box is tight
    skip = rng.random(carved.shape) < 0.05
    lo, hi, inside, labels, size, depth = interior_components(carved, skip)
    want = (carved < 0) & ~skip
    box = ndimage.find_objects(want.astype(np.int8))[0]
    assert tuple(lo) == tuple(s.start for s in box) and tuple(hi) == tuple(s.stop for s in box)
    np.testing.assert_array_equal(inside, want[box])
    ref, n = ndimage.label(want[box], structure=_FULL)
    np.testing.assert_array_equal(labels, ref)
    np.testing.assert_array_equal(size, np.bincount(ref.ravel(), minlength=n + 1) * (np.arange(n + 1) > 0))
    deepest = np.zeros(n + 1)
    np.minimum.at(deepest, ref[want[box]], carved[box][want[box]])
    np.testing.assert_array_equal(depth, -deepest)


def test_no_interior_gives_an_empty_box():
    lo, hi, inside, labels, size, depth = interior_components(np.ones((4, 4, 4), np.float32),
                                                              np.zeros((4, 4, 4), bool))
    assert np.any(hi <= lo) and inside.size == 0 and len(size) == 1
