"""Convex split of a voxelised shape by Monte-Carlo tree search (§3.3.1, after CoACD).

The interior is first split into its 26-connected components. Then, repeatedly, the most
concave part (concavity of :mod:`lightsq.geometry.convexity`, above ``threshold``) is cut
by one candidate plane (:mod:`lightsq.geometry.slices`); a cut keeps each side's
26-connected components as separate parts, so it may yield more than two pieces.

Search (CoACD's scheme on voxels): a state is the set of parts, an action cuts the state's
most concave part by a plane that crosses it. A tree of depth ``max_depth`` is grown for
``iterations`` iterations -- UCB1 selection, expansion of one untried action drawn by a
seeded ``numpy.random.Generator``, a greedy rollout (each step the cut with the lowest
resulting cost) to the remaining depth -- and the first action of the best path found is
committed ("plan a few steps, take one"). The cost of a state is
``max_p e_p + eta * sum_p e_p`` with ``e_p = max(c_p - threshold, 0)``: the worst
concavity, with a small share of the others so that cutting one of two equally bad parts
counts as progress. The reward of a state is its relative cost reduction from the root
minus ``part_penalty`` per extra part (equal concavity with fewer parts wins), and a path
is worth its best state -- tree part and rollout -- since the split may stop anywhere;
rewarding only the state after exactly ``max_depth`` cuts made the search commit cuts
whose promised gain a forced later cut had spoiled.

A cut is admissible only if every piece keeps ``min_part_voxels`` voxels (no slivers); a
part is left alone once its concavity is below ``threshold``, it has no admissible cut, or
the search finds no path that lowers the cost; the loop ends there or at ``max_parts``.

Given the shape's surface (:func:`~lightsq.geometry.voxelparts.surface_offsets`), a second
pass runs the same loop on the first pass's parts with the surface term ``h_s`` in every
concavity: it reopens the parts whose crease the lattice missed. Parts the first pass
could not improve stay as they are, and ``max_parts`` counts both passes.

Speed: every part is identified by a hash of its voxel set, and its concavity, its split
by each plane and its ranking of cuts are computed once (axis-aligned cuts commute, so
different paths meet the same parts again). Each tree node offers only its target part's
``branching`` best cuts; they are found by branch and bound on the cheap volume term
(``k R_v`` needs only the hull, the Hausdorff term a distance query), so most pieces never
get their ``h`` computed. On the 100^3 chair with 17 saliency planes this takes ~3 s.
"""

from __future__ import annotations

import hashlib
import math

import numpy as np
from scipy import ndimage

from ..progress import report
from .convexity import PartHull
from .labelkernels import cut_pieces
from .voxelparts import box_slices
from .grid import Grid
from .slices import Plane

_FULL = np.ones((3, 3, 3), bool)          # 26-connectivity


def components(interior: np.ndarray) -> tuple[np.ndarray, int]:
    """26-connected components of a mask, ``(labels (r, r, r) int32 in 1..n, n)``."""
    labels, n = ndimage.label(np.asarray(interior, bool), structure=_FULL)
    return labels.astype(np.int32), int(n)


def single_part(interior: np.ndarray) -> np.ndarray:
    """The ``none`` variant: one part per 26-connected component, no cut.

    Parameters
    ----------
    interior : (r, r, r) bool

    Returns
    -------
    (r, r, r) int32
        -1 outside, parts 0..P-1 ordered by decreasing size (ties: first voxel in C order).
    """
    labels, _ = components(interior)
    boxes = ndimage.find_objects(labels)
    return _write([([b.start for b in box], labels[box] == i)
                   for i, box in enumerate(boxes, start=1)], labels.shape)


def _write(parts, shape) -> np.ndarray:
    """Label image of cropped parts ``[(lo, mask)]``, ordered by (-size, first voxel)."""
    order = []
    for j, (lo, m) in enumerate(parts):
        first = np.argwhere(m)[0] + np.asarray(lo)
        order.append((-int(m.sum()), int(np.ravel_multi_index(tuple(first), shape)), j))
    out = np.full(shape, -1, np.int32)
    for new, (_, _, j) in enumerate(sorted(order)):
        lo, m = parts[j]
        out[box_slices(lo, m.shape)][m] = new
    return out


class _Parts:
    """Registry of parts (cropped masks), their concavities, splits and ranked cuts."""

    def __init__(self, planes, voxel, min_voxels, k_rv, threshold, eta, surface=None,
                 interior=None):
        self.planes, self.voxel, self.min_voxels, self.k_rv = planes, voxel, min_voxels, k_rv
        self.thr, self.eta, self.surface, self.interior = threshold, eta, surface, interior
        self.lo, self.mask, self.hull = {}, {}, {}
        self._split, self._ranked, self._conc = {}, {}, {}

    def add(self, lo, mask) -> bytes:
        lo = tuple(int(v) for v in lo)
        h = hashlib.blake2b(digest_size=16)
        h.update(np.asarray(lo + mask.shape, np.int64).tobytes())
        h.update(np.packbits(mask).tobytes())
        key = h.digest()
        if key not in self.hull:
            self.lo[key], self.mask[key] = lo, mask
            self.hull[key] = PartHull(mask, self.voxel, self.surface, lo=lo,
                                      interior=self.interior)
        return key

    def size(self, key) -> int:
        return self.hull[key].n

    def conc(self, key) -> float:
        """Exact concavity ``max(h, h_s, k R_v)`` (``h``, ``h_s`` computed on first use)."""
        c = self._conc.get(key)
        if c is None:      # the search asks tens of thousands of times, mostly again
            c = self._conc[key] = self.hull[key].terms().value(self.k_rv)
        return c

    def split(self, key, j):
        """Keys of the pieces of part ``key`` cut by plane ``j``; None if not admissible.

        Each side's 26-connected components are pieces; a piece under ``min_voxels`` is
        glued to the largest piece it touches across the plane (the part is connected, so
        there is one). The cut is admissible if it leaves two or more pieces, all at least
        ``min_voxels``.
        """
        if (key, j) in self._split:
            return self._split[(key, j)]
        p: Plane = self.planes[j]
        lo, mask = self.lo[key], self.mask[key]
        cut = p.index - lo[p.axis]
        out = None
        if 0 < cut < mask.shape[p.axis] and self.size(key) >= 2 * self.min_voxels:
            lab, size, box = cut_pieces(np.ascontiguousarray(np.moveaxis(mask, p.axis, 0)), cut,
                                        self.min_voxels)
            live = np.flatnonzero(size)
            if len(live) >= 2 and size[live].min() >= self.min_voxels:
                keys = []
                for i in live:
                    b = box[i]
                    pm = lab[b[0]:b[3], b[1]:b[4], b[2]:b[5]] == i
                    off = [int(v) for v in b[1:3]]
                    off.insert(p.axis, int(b[0]))                # undo the moveaxis
                    keys.append(self.add([o + q for o, q in zip(lo, off)],
                                         np.moveaxis(pm, 0, p.axis)))
                out = tuple(sorted(keys))
        self._split[(key, j)] = out
        return out

    def _local(self, pieces, exact: bool) -> float:
        """Cost of a part's pieces: ``max e + eta sum e``, exact or from ``k R_v`` bounds."""
        c = [self.conc(k) if exact else self.hull[k].lower_bound(self.k_rv) for k in pieces]
        e = [max(v - self.thr, 0.0) for v in c]
        return max(e) + self.eta * sum(e)

    def largest(self, key, j) -> int:
        """Voxels of the largest piece that plane ``j`` cuts from part ``key``."""
        return max(self.size(k) for k in self.split(key, j))

    def ranked(self, key, m: int):
        """The ``m`` best cuts of a part, ``[(cost, n_pieces, -largest piece, j)]``.

        Ordered by the cost of the pieces, then fewer pieces, then the larger largest
        piece: of two equally convex cuts, the one that trims a smaller limb off an intact
        body (an L's short arm off its long one) rather than halving the body.

        Branch and bound: every admissible cut gets the cheap bound from ``k R_v``; exact
        costs (with ``h``) are computed in bound order until the ``m``-th best exact cost
        is below every remaining bound.
        """
        if key not in self._ranked:
            cands = []
            for j in range(len(self.planes)):
                pcs = self.split(key, j)
                if pcs is not None:
                    cands.append((self._local(pcs, False), len(pcs), -self.largest(key, j), j))
            cands.sort()
            self._ranked[key] = [cands, []]              # bounds left, exact results
        cands, done = self._ranked[key]
        while cands and (len(done) < m or cands[0][:3] <= done[m - 1][:3]):
            _, npc, big, j = cands.pop(0)
            done.append((self._local(self.split(key, j), True), npc, big, j))
            done.sort()
        return done[:m]


class _Search:
    """One decomposition: greedy or MCTS steps over a :class:`_Parts` registry."""

    def __init__(self, parts: _Parts, part_penalty, max_parts, branching, frozen: set[bytes]):
        self.P, self.pen, self.max_parts, self.branching = parts, part_penalty, max_parts, \
            branching
        self.frozen = frozen              # parts no cut improves (shared across passes)

    def excess(self, key) -> float:
        return 0.0 if key in self.frozen else max(self.P.conc(key) - self.P.thr, 0.0)

    def cost(self, state) -> float:
        e = [self.excess(k) for k in state]
        return max(e, default=0.0) + self.P.eta * sum(e)

    def target(self, state):
        """Most concave part with an admissible cut, or None (the state is final)."""
        if len(state) >= self.max_parts:
            return None
        for key in sorted(state, key=lambda k: (-self.excess(k), k)):
            if self.excess(key) <= 0.0:
                return None
            if self.P.ranked(key, 1):
                return key
        return None

    def apply(self, state, key, j):
        rest = list(state)
        rest.remove(key)
        return tuple(sorted(rest + list(self.P.split(key, j))))

    def rollout(self, state, steps, score):
        """Greedy cuts from ``state`` (each step the best cut of the current target part);
        returns the best ``score`` of the states it passes through (``-inf`` if none)."""
        best = -math.inf
        for _ in range(steps):
            key = self.target(state)
            if key is None:
                break
            state = self.apply(state, key, self.P.ranked(key, 1)[0][-1])
            best = max(best, score(state))
        return best

    def reward(self, root_state, root_cost, state) -> float:
        gain = (root_cost - self.cost(state)) / root_cost
        return gain - self.pen * (len(state) - len(root_state))

    def mcts_action(self, state, key, max_depth, iterations, rng, c_ucb):
        """Best first action on ``state`` and its path reward."""
        root_cost = self.cost(state)
        score = lambda st: self.reward(state, root_cost, st)   # noqa: E731
        root = _Node(state, 0, None, None)
        for _ in range(iterations):
            if root.exhausted:
                break
            node = root
            while not node.exhausted and node.untried == [] and node.children:
                live = [c for c in node.children if not c.exhausted]
                if not live:
                    break
                ln = math.log(node.visits)
                node = max(live, key=lambda c: (c.total / c.visits
                                                + c_ucb * math.sqrt(ln / c.visits), -c.action))
            if node.untried is None:
                tgt = key if node is root else self.target(node.state)
                node.target = tgt
                node.untried = [] if tgt is None or node.depth >= max_depth else \
                    [c[-1] for c in self.P.ranked(tgt, self.branching)]
            if node.untried:
                j = node.untried.pop(int(rng.integers(len(node.untried))))
                child = _Node(self.apply(node.state, node.target, j), node.depth + 1, node, j)
                child.path = max(node.path, score(child.state))
                node.children.append(child)
                node = child
            # the split may stop anywhere: a path is worth its best state
            r = max(node.path, self.rollout(node.state, max_depth - node.depth, score))
            if node.depth >= max_depth or self.target(node.state) is None:
                node.exhausted = True
            n = node
            while n is not None:
                n.visits += 1
                n.total += r
                n.best = max(n.best, r)
                if n.untried == [] and n.children and all(c.exhausted for c in n.children):
                    n.exhausted = True
                n = n.parent
        if not root.children:
            return None, -math.inf
        # equal rewards (common: fully convex outcomes) go to the cut keeping the larger piece
        top = max(c.best for c in root.children)
        tied = [c for c in root.children if c.best >= top - 1e-9]
        best = max(tied, key=lambda c: (self.P.largest(key, c.action), c.visits, -c.action))
        return best.action, top


class _Node:
    __slots__ = ("state", "depth", "parent", "action", "children", "untried", "target",
                 "visits", "total", "best", "exhausted", "path")

    def __init__(self, state, depth, parent, action):
        self.state, self.depth, self.parent, self.action = state, depth, parent, action
        self.children, self.untried, self.target = [], None, None
        self.visits, self.total, self.best, self.exhausted = 0, 0.0, -math.inf, False
        self.path = -math.inf                 # best reward of the states from the root to here


def convex_split(interior: np.ndarray, grid: Grid, planes: list[Plane], *,
                 threshold: float = 0.05, max_depth: int = 3, iterations: int = 60,
                 min_part_voxels: int = 125, max_parts: int = 32, eta: float = 0.1,
                 part_penalty: float = 0.03, c_ucb: float = 0.7, k_rv: float = 0.3,
                 branching: int = 4, seed: int = 0,
                 surface: np.ndarray | None = None) -> np.ndarray:
    """Split the interior into near-convex parts by cuts along candidate planes.

    Parameters
    ----------
    interior : (r, r, r) bool
        Interior voxels (``sdf < 0``).
    grid : Grid
        Supplies the voxel size, so concavities and ``threshold`` are in normalized units.
    planes : list of Plane
        Candidate cutting planes (e.g. :func:`~lightsq.geometry.slices.saliency_planes`).
    threshold : float
        Parts whose concavity (``max(h, h_s, k R_v)``, normalized units) is at most this
        are done.
    max_depth : int
        Planning horizon in cuts; 1 is greedy one-step cutting.
    iterations : int
        MCTS iterations per committed cut (the search stops early once its tree is spent).
    min_part_voxels : int
        Smallest piece a cut may leave; parts under twice this are never cut.
    max_parts : int
        Stop once this many parts exist.
    eta, part_penalty, c_ucb, k_rv : float
        Share of the other parts' excess in the cost, reward penalty per extra part, UCB1
        exploration constant, weight of the volume term of the concavity.
    branching : int
        Actions per tree node: the ``branching`` best cuts of the node's target part by the
        cost of their pieces (progressive pruning; the rollout takes the best one).
    seed : int
        Seed of the Generator that orders expansions; equal seeds give equal labels.
    surface : (r, r, r, 3) float, optional
        :func:`~lightsq.geometry.voxelparts.surface_offsets` of the shape. With it a second
        pass reopens the parts the first (lattice-only) pass left, now with the surface
        term ``h_s`` in every concavity; parts the first pass could not improve stay as
        they are. Why two passes: during the search most parts are tentative pieces
        whose cuts sit a voxel or more off a junction, and ``h_s`` charges the rim such a
        cut leaves (twice the misplacement on a steep junction), so with ``h_s`` from the
        start the search cuts far more and abstracts real meshes worse (measured: mean N
        +12 %, IoU -0.005 on the development set); the finished parts are where a crease
        the lattice missed (a hat's brim on a head) is real.

    Returns
    -------
    (r, r, r) int32
        -1 outside, parts 0..P-1 ordered by decreasing size.
    """
    interior = np.asarray(interior, bool)
    rng = np.random.Generator(np.random.PCG64(seed))
    passes = [None] if surface is None else [None, surface]
    labels, _ = components(interior)
    pieces = [([b.start for b in box], labels[box] == i)
              for i, box in enumerate(ndimage.find_objects(labels), start=1)]
    frozen: set[bytes] = set()
    for field in passes:
        reg = _Parts(list(planes), grid.voxel, int(min_part_voxels), k_rv, float(threshold),
                     eta, field, interior)
        search = _Search(reg, part_penalty, int(max_parts), int(branching), frozen)
        state = tuple(sorted(reg.add(lo, m) for lo, m in pieces))
        state = _decompose(search, state, max_depth, iterations, rng, c_ucb)
        pieces = [(reg.lo[k], reg.mask[k]) for k in state]
    return _write(pieces, interior.shape)


def _decompose(search: _Search, state, max_depth, iterations, rng, c_ucb):
    """Cut the state's most concave part until every part is done; the final state."""
    while True:
        report("parts", len(state), search.max_parts)
        key = search.target(state)
        if key is None:
            return state
        if max_depth <= 1:
            nxt = search.apply(state, key, search.P.ranked(key, 1)[0][-1])
            ok = search.reward(state, search.cost(state), nxt) > 0.0
        else:
            j, r = search.mcts_action(state, key, max_depth, iterations, rng, c_ucb)
            ok = j is not None and r > 0.0
            nxt = search.apply(state, key, j) if ok else state
        if not ok:
            search.frozen.add(key)       # no cut helps: the part stays as it is
            continue
        state = nxt


def greedy_split(interior: np.ndarray, grid: Grid, planes: list[Plane], **kw) -> np.ndarray:
    """:func:`convex_split` with one-step greedy cutting (``max_depth=1``), for ablation."""
    kw["max_depth"] = 1
    return convex_split(interior, grid, planes, **kw)
