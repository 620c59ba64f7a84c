"""Structure alignment on shapes with known parts (the paper only had a user study).

A shape built as a union of parts (``lightsq.shapes``) assigns every point inside a part
to that part, a point where parts overlap to each of them, and a point outside them all
to the part whose own radial distance is smallest there. A primitive is *pure* when at
least ``purity`` of its volume (its voxels on the grid) lies in a single known part; the
shape is well structured when most primitives are pure and every known part holds at
least one pure primitive.

Where two parts overlap, the overlap is a piece of both: the snowman's head pokes into its
hat, and a primitive that is exactly the hat box is all hat. Where the smallest radial
distance decided there too, it split the overlap along a tie of two distance
approximations, not along any crease, and that primitive read 91 % hat.
"""

from __future__ import annotations

import numpy as np

from ..geometry import superquadric as sq
from ..geometry.grid import Grid
from ..geometry.occupancy import index_box


def structure_scores(primitives, parts, frame, grid: Grid, purity: float = 0.9) -> dict:
    """Purity of primitives with respect to known parts.

    Parameters
    ----------
    primitives : sequence of Primitive
        In the normalized frame.
    parts : list of (shape, scale, rotation, translation)
        The known parts, in the input mesh's coordinates.
    frame : Frame
        Maps normalized points to the input's coordinates.
    grid : Grid
        Where primitive volumes are measured.

    Returns
    -------
    dict with ``pure_share`` (share of pure primitives), ``parts_covered`` (share of known
    parts holding a pure primitive), ``part_of`` (the part of each pure primitive, -1 for
    impure ones) and ``purity`` (each primitive's largest single-part volume share).
    """
    shares, owner = [], []
    for prim in primitives:
        lo, hi = index_box(prim.params(), grid)
        pts = grid.centers(lo, hi)
        pts = pts[sq.inside(pts, *prim.params())] if len(pts) else pts
        if len(pts) == 0:
            shares.append(0.0)
            owner.append(-1)
            continue
        world = frame.to_world(pts)
        member = np.stack([sq.inside(world, *p) for p in parts], 1)
        outside = ~member.any(axis=1)
        nearest = np.argmin(np.stack([sq.radial_sdf(world[outside], *p) for p in parts], 1), axis=1)
        member[np.flatnonzero(outside), nearest] = True
        counts = member.sum(axis=0)
        best = int(np.argmax(counts))
        shares.append(float(counts[best] / len(pts)))
        owner.append(best if counts[best] >= purity * len(pts) else -1)
    owner = np.array(owner, dtype=np.int64)
    covered = {int(k) for k in owner if k >= 0}
    return {"pure_share": float(np.mean(owner >= 0)) if len(owner) else 0.0,
            "parts_covered": len(covered) / len(parts),
            "part_of": owner.tolist(), "purity": shares}
