"""Multiscale fitting (§3.5, Eq. 8): refine one primitive's region at a finer resolution.

For a primitive ``theta = [e1, e2, a, g(R, t)]`` the axis-aligned dilated version
``theta~ = [e1, e2, a + delta, g(0, 0)]`` (Eq. 8) delimits the region to refine. The
shape's SDF is sampled *from the mesh* (the coarse grid holds no finer detail) at the
points ``g(x)`` for ``x`` inside ``theta~``, on a cubic grid of the region's own frame, so
the region is axis-aligned there. The field is limited to ``theta~`` and the other
primitives are carved out of it (Eq. 6), so refined primitives neither leave the region
nor enter their neighbours; it is split evenly along each axis and every partition is
filled with the carving fill. The results map back through ``g``.

Which partition count? The paper splits evenly "along each axis". On a region that one
superquadric already fits well (a large smooth part), fitting the partitions separately
can cover it *worse* than the primitive it replaces, while on an irregular region it
helps. :func:`refine_region` therefore fits each candidate of ``options`` (default: 2,
the paper's even split; 1, the region fitted afresh as one partition; ``"refit"``, the
original refitted from its own state against the finer field, as regrow refits a block
(Eq. 7); ``"stack"``, the original kept and the residual filled around it,
"block-stacking" as in the paper's Fig. 9; every candidate but the split fills its
residual) and keeps the candidate with the best IoU inside the region at that resolution;
when none beats the original primitive there, the original stays. A refinement so never
makes a region's IoU worse at the resolution it was refined at (coverage spilling out of
the region or into a neighbour counts against a candidate).

Local fit quality (:func:`worst_fits`, by default the mean surface error) picks the worst
primitives for ``auto`` targets; :func:`refine_primitives` refines a set of targets of
one abstraction.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from . import superquadric as sq
from .blocks import block_fit, regrow
from .carve import carve_into
from .fill import FillConfig, carving_fill
from .fit import FitConfig
from .grid import Grid
from .meshsdf import MeshSDF
from .occupancy import union_inside


def region_frame(params, delta: float):
    """Half-size ``L`` of the cube holding the dilated primitive, and its scales."""
    dil = np.asarray(params[1], dtype=np.float64) + delta
    return float(np.max(dil)), dil


def to_region(params, frame_params, L: float):
    """A primitive in the region's unit frame ``u = R^T (p - t) / L``."""
    s, a, R, t = params
    _, _, R0, t0 = frame_params
    return (np.asarray(s), np.asarray(a) / L, R0.T @ np.asarray(R), R0.T @ (np.asarray(t) - t0) / L)


def from_region(params, frame_params, L: float):
    """Inverse of :func:`to_region`."""
    s, a, R, t = params
    _, _, R0, t0 = frame_params
    return (np.asarray(s), np.asarray(a) * L, R0 @ np.asarray(R), R0 @ (np.asarray(t) * L) + t0)


class Region:
    """The target's region sampled at ``resolution^3`` in its own frame (Eq. 8).

    Attributes
    ----------
    field : (r, r, r) float32
        Mesh SDF divided by ``L``, exterior outside ``theta~`` and inside the others.
    grid : Grid
        Over the region's unit cube.
    L : float
        Region half-size in normalized units.
    local_target : (shape, scale, rotation, translation)
        The target in the region's frame.
    scales : (3,) float
        The dilated primitive's scales in region units.
    mask : (r^3,) bool
        Voxels inside ``theta~`` and outside every other primitive: where IoU is measured.
    """

    def __init__(self, target, others, sdf_at, delta: float, resolution: int):
        L, dil = region_frame(target, delta)
        grid = Grid(int(resolution))
        u = grid.centers()
        p = target[3] + (L * u) @ np.asarray(target[2]).T
        field = np.asarray(sdf_at(p), dtype=np.float64) / L
        # Eq. (8): only points inside the axis-aligned dilated primitive belong to the region.
        inside_dil = sq.radial_sdf(u, target[0], dil / L, np.eye(3), np.zeros(3))
        field = np.maximum(field, inside_dil).astype(np.float32).reshape(grid.shape)
        local = [to_region(other, target, L) for other in others]
        for o in local:
            carve_into(field, grid, o)
        self.target, self.field, self.grid, self.L = target, field, grid, L
        self.local_target = to_region(target, target, L)
        self.scales = dil / L
        self.mask = (inside_dil <= 0) & ~union_inside(local, grid).reshape(-1)
        self._shape_in = (field.reshape(-1) < 0) & self.mask

    def iou(self, primitives) -> float:
        """IoU of the primitives' union and the shape inside the region (normalized-frame
        primitives; the target itself before refinement, its replacements after).

        The shape counts inside :attr:`mask` only (the rest belongs to other primitives),
        but coverage anywhere in the region's cube counts: a candidate that spills out of
        the dilated primitive or into a neighbour pays for it as false positives.
        """
        cover = union_inside([to_region(p, self.target, self.L) for p in primitives],
                             self.grid).reshape(-1)
        union = np.count_nonzero(self._shape_in | cover)
        return float(np.count_nonzero(self._shape_in & cover) / union) if union else 1.0


def split_counts(scales: np.ndarray, splits: int, min_ratio: float) -> list[int]:
    """Partitions per axis: ``splits`` along axes at least ``min_ratio`` of the longest.

    The paper splits "evenly along each axis"; halving the thin axis of a plate-like
    primitive leaves slabs too thin to fit, so short axes stay whole (``min_ratio = 0``
    splits every axis, as written).
    """
    longest = float(np.max(scales))
    return [splits if s >= min_ratio * longest else 1 for s in scales]


def partition_labels(field: np.ndarray, grid: Grid, scales_u: np.ndarray, counts):
    """Label the region's interior voxels by the even partition of its dilated box.

    Returns ``(r, r, r)`` int32: partition index inside the shape, -1 elsewhere.
    """
    ax = grid.axis()
    cell = []
    for d, (s, n) in enumerate(zip(scales_u, counts)):
        edges = np.linspace(-s, s, n + 1)[1:-1]
        cell.append(np.searchsorted(edges, ax))
    idx = (cell[0][:, None, None] * counts[1] + cell[1][None, :, None]) * counts[2] \
        + cell[2][None, None, :]
    return np.where(field < 0, idx, -1).astype(np.int32)


def fit_partitions(region: Region, cfg: FillConfig, splits: int, min_ratio: float = 0.5):
    """The region's superquadrics for one partition count, in the normalized frame.

    The partitions are fitted as Light-SQ fits convex parts (§3.3.2): one superquadric
    per partition on its own SDF (block), each refitted against the region carved by the
    others so the partition cuts do not become seams (regrow), then the carving fill of
    what is left.
    """
    counts = split_counts(region.scales * region.L, splits, min_ratio)
    labels = partition_labels(region.field, region.grid, region.scales, counts)
    block, _ = block_fit(labels, region.field, region.grid, cfg.fit, cfg.min_new_voxels)
    return _regrown_with_fill(region, block, cfg)


def stack(region: Region, cfg: FillConfig):
    """The target kept, and the carving fill of what it leaves in the region at the finer
    resolution stacked onto it (the paper's "block-stacking fashion", Fig. 9)."""
    carved = np.array(region.field, dtype=np.float32, copy=True)
    owner = np.full(region.grid.shape, -1, np.int32)
    carve_into(carved, region.grid, region.local_target, owner, 0)
    return _with_fill(region, [region.target], carved, owner, cfg)


def refit(region: Region, cfg: FillConfig):
    """The target refitted from its own state against the region's finer field (as regrow
    refits a block, Eq. 7), and the carving fill of what it leaves. A large smooth part
    that one superquadric already fits well gains most from this: its coarse fit only saw
    the 100^3 surface, and its residual is a rim of slivers too thin to fill."""
    return _regrown_with_fill(region, [region.local_target], cfg)


def _regrown_with_fill(region: Region, blocks, cfg: FillConfig):
    """``blocks`` (region frame) regrown against the region (Eq. 7), and the carving
    fill of what they leave, mapped back to the normalized frame."""
    params, _, carved, owner = regrow(blocks, region.field, region.grid, cfg.fit,
                                      cfg.min_new_voxels)
    return _with_fill(region, [from_region(p, region.target, region.L) for p in params],
                      carved, owner, cfg)


def _with_fill(region: Region, placed, carved, owner, cfg: FillConfig):
    """``placed`` (normalized frame, already carved into ``carved``) and the carving fill
    of what they leave in the region, mapped back to the normalized frame."""
    rest = carving_fill(carved, region.grid, cfg, owner=owner, start_index=len(placed))
    return list(placed) + [from_region(p, region.target, region.L) for p in rest.primitives]


#: Candidates that are not a partition count (see the module docstring).
NAMED = {"stack": stack, "refit": refit}


class Refinement(NamedTuple):
    """What :func:`refine_region` chose for one target."""

    primitives: list  # normalized frame; ``[target]`` when nothing beat it
    before: float  # the target's IoU inside its region
    after: float  # the chosen candidate's (``== before`` when kept)
    choice: object  # the winning option, ``None`` when the target stays


def refine_region(region: Region, cfg: FillConfig, options=(2, 1, "refit", "stack"),
                  min_ratio: float = 0.5) -> Refinement:
    """The best refinement of the region's target.

    Each option is a partition count per axis (:func:`fit_partitions`) or a name of
    :data:`NAMED`; the candidate with the highest :meth:`Region.iou` wins if it beats the
    target's own, otherwise the target stays.
    """
    before = region.iou([region.target])
    best = Refinement([region.target], before, before, None)
    for opt in options:
        cand = NAMED[opt](region, cfg) if opt in NAMED else fit_partitions(
            region, cfg, int(opt), min_ratio)
        iou = region.iou(cand)
        if cand and iou > best.after:
            best = Refinement(cand, before, iou, opt)
    return best


def split_options(splits) -> tuple:
    """``splits`` (one option or a sequence) checked: partition counts (>= 1) and the
    names of :data:`NAMED`. Raises ``ValueError`` naming the first bad option."""
    opts = splits if isinstance(splits, (list, tuple)) else (splits,)
    out = []
    for o in opts:
        if o in NAMED:
            out.append(o)
        elif isinstance(o, int) and not isinstance(o, bool) and o >= 1:
            out.append(int(o))
        else:
            raise ValueError(f"{o!r} is neither a partition count (>= 1) nor one of "
                             f"{', '.join(NAMED)}")
    return tuple(out)


def region_fill_config(fit: FitConfig, voxel_factor: float, min_radius: float,
                       min_component_voxels: int, min_new_voxels: int,
                       max_failures: int) -> FillConfig:
    """The region's carving fill: sizes given in main-grid voxels, on a grid
    ``voxel_factor`` times finer (lengths scale by it, voxel counts by its cube)."""
    f = voxel_factor
    return FillConfig(fit=fit, min_radius=min_radius * f,
                      min_component_voxels=int(min_component_voxels * f ** 3),
                      min_new_voxels=int(min_new_voxels * f ** 3), init_reach=np.inf,
                      max_failures=max_failures)


def region_resolution(scale, delta: float, voxel: float, voxel_factor: float,
                      max_resolution: int) -> int:
    """Cells per axis of a region's grid with voxels ``voxel_factor`` times finer than
    ``voxel``, for a primitive of scales ``scale`` (3,) dilated by ``delta`` (at least
    16, at most ``max_resolution``)."""
    L = float(np.max(scale)) + delta
    return int(np.clip(np.ceil(2 * L * voxel_factor / voxel), 16, max_resolution))


def refine_primitives(primitives, targets, vertices: np.ndarray, faces: np.ndarray,
                      grid: Grid, cfg: FillConfig, options=(2, 1, "refit", "stack"), *,
                      delta: float = 0.04, voxel_factor: float = 2.0,
                      max_resolution: int = 128, min_ratio: float = 0.5,
                      sign: str = "auto", sign_rays: int = 3) -> dict:
    """Refine each target of an abstraction in its own region (:func:`refine_region`).

    Parameters
    ----------
    primitives : sequence of (shape, scale, rotation, translation)
        The abstraction, normalized frame.
    targets : iterable of int
        Indices into ``primitives``.
    vertices : (n, 3) float
        The mesh in the normalized frame (the regions are sampled from it).
    faces : (m, 3) int
    grid : Grid
        The main grid (its voxel sets the regions' resolution).
    cfg : FillConfig
        The regions' fill (:func:`region_fill_config`).

    Returns
    -------
    dict index -> Refinement, for the targets in increasing order
    """
    sdf_at = MeshSDF(vertices, faces, sign, sign_rays)
    out = {}
    for i in sorted(set(targets)):
        target = primitives[i]
        others = [q for j, q in enumerate(primitives) if j != i]
        res = region_resolution(target[1], delta, grid.voxel, voxel_factor, max_resolution)
        out[i] = refine_region(Region(target, others, sdf_at, delta, res), cfg, options,
                               min_ratio)
    return out


#: Rankings :func:`worst_fits` knows.
MEASURES = ("mean", "total")


def worst_fits(primitives, sdf: np.ndarray, grid: Grid, k: int, measure: str = "mean"):
    """Ids of the ``k`` primitives with the worst local fit, sorted.

    ``measure="mean"`` ranks by the misfit charged to a primitive (:func:`local_errors`)
    per unit of its surface, in voxels: the mean depth of the layer where shape and
    primitives disagree around it, i.e. its mean surface error. ``"total"`` ranks by the
    misfit volume itself, which grows with a primitive's size and so picks the largest
    primitives, often well-fitted plates that no finer fit improves.
    """
    if measure not in MEASURES:
        raise ValueError(f"measure must be one of {MEASURES}, got {measure!r}")
    err = local_errors(primitives, sdf, grid).astype(np.float64)
    if measure == "mean":
        area = np.array([sq.surface_area(p[0], p[1]) for p in primitives]) / grid.voxel ** 2
        err = err / np.maximum(area, 1e-12)
    return sorted(int(i) for i in np.argsort(-err, kind="stable")[: int(k)])


def local_errors(primitives, sdf: np.ndarray, grid: Grid) -> np.ndarray:
    """Misfit volume near each primitive: voxels where shape and union disagree.

    Every voxel where the input's interior and the primitives' union differ is charged
    to the primitive whose radial SDF is smallest there (the nearest by radial distance).

    Returns
    -------
    (N,) int, voxels charged to each primitive
    """
    n = len(primitives)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    pts = grid.centers()
    covered = union_inside(primitives, grid).reshape(-1)
    wrong = np.flatnonzero((np.asarray(sdf).reshape(-1) < 0) != covered)
    if len(wrong) == 0:
        return np.zeros(n, dtype=np.int64)
    d = np.stack([sq.radial_sdf(pts[wrong], *p) for p in primitives], axis=1)
    return np.bincount(np.argmin(d, axis=1), minlength=n).astype(np.int64)
