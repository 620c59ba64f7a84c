"""slice_planes, convex_split and merge (§3.3.1) as stage nodes."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.voxelparts import surface_offsets
from ..geometry.hulls import label_by_hulls
from ..geometry.mcts import convex_split, single_part
from ..geometry.merge import adaptive_merge, no_merge
from ..geometry.slices import saliency_planes, uniform_planes
from ..pipeline import Stage
from . import keys
from .history import PartGraph


@dataclass(frozen=True)
class SaliencyPlanes(Stage):
    """Top-K axis-aligned planes by structural saliency S_i = a M~_i + (1 - a) dN~_i.

    The readings of the paper's open points (K per axis or overall, normalisation, sign
    of M_i) are parameters; see :func:`lightsq.geometry.slices.saliency_planes`.
    """

    inputs = (keys.SDF, keys.GRID)
    outputs = (keys.PLANES,)
    version = 1

    alpha: float = 0.7
    k: int = 6
    min_spacing: float = 0.1
    per_axis: bool = True
    normalize: str = "global"
    sign: str = "positive"
    refine_steps: bool = False

    def __call__(self, sdf, grid):
        planes = saliency_planes(np.asarray(sdf), grid, alpha=self.alpha, k=self.k,
                                 min_spacing=self.min_spacing, per_axis=self.per_axis,
                                 normalize=self.normalize, sign=self.sign,
                                 refine_steps=self.refine_steps)
        return {keys.PLANES.name: tuple(planes)}


@dataclass(frozen=True)
class UniformPlanes(Stage):
    """Evenly spaced planes on each axis (CoACD-style sampling, for ablation)."""

    inputs = (keys.SDF, keys.GRID)
    outputs = (keys.PLANES,)
    version = 1

    n_per_axis: int = 6

    def __call__(self, sdf, grid):
        planes = uniform_planes(np.asarray(sdf), grid, n_per_axis=self.n_per_axis)
        return {keys.PLANES.name: tuple(planes)}


@dataclass(frozen=True)
class MCTSSplit(Stage):
    """CoACD-style Monte-Carlo tree search over the candidate planes, on voxel parts."""

    inputs = (keys.SDF, keys.GRID, keys.PLANES)
    outputs = (keys.PARTS,)
    # 2: equally good cuts keep the larger piece; 3: a tie's reward is the top one;
    # 4: the surface term's second pass; 5: the Hausdorff term always exact
    version = 5

    threshold: float = 0.05
    max_depth: int = 3
    iterations: int = 60
    min_part_voxels: int = 125
    max_parts: int = 32
    seed: int = 0
    surface_term: bool = True

    def __call__(self, sdf, grid, planes):
        sdf = np.asarray(sdf)
        surface = surface_offsets(sdf, grid.voxel) if self.surface_term else None
        labels = convex_split(sdf < 0, grid, list(planes), threshold=self.threshold,
                              max_depth=self.max_depth, iterations=self.iterations,
                              min_part_voxels=self.min_part_voxels, max_parts=self.max_parts,
                              seed=self.seed, surface=surface)
        return {keys.PARTS.name: labels}


@dataclass(frozen=True)
class CoACDSplit(Stage):
    """The ``coacd`` package (Wei et al. 2022) on the normalized mesh, its convex parts
    voxelized into the same label volume as the MCTS split, for comparison."""

    inputs = (keys.MESH, keys.FRAME, keys.SDF, keys.GRID)
    outputs = (keys.PARTS,)
    version = 1

    threshold: float = 0.05
    max_convex_hull: int = -1
    preprocess_mode: str = "auto"
    resolution: int = 2000
    mcts_iterations: int = 150
    seed: int = 0

    def __call__(self, mesh, frame, sdf, grid):
        import coacd  # optional: only this variant needs it

        coacd.set_log_level("error")
        cm = coacd.Mesh(np.asarray(frame.to_normalized(mesh.vertices)), np.asarray(mesh.faces))
        parts = coacd.run_coacd(cm, threshold=self.threshold,
                                max_convex_hull=self.max_convex_hull,
                                preprocess_mode=self.preprocess_mode, resolution=self.resolution,
                                mcts_iterations=self.mcts_iterations, seed=self.seed)
        hulls = [np.asarray(v) for v, _ in parts]
        return {keys.PARTS.name: label_by_hulls(np.asarray(sdf) < 0, grid, hulls)}


@dataclass(frozen=True)
class NoSplit(Stage):
    """One part per connected component of the interior."""

    inputs = (keys.SDF, keys.GRID, keys.PLANES)
    outputs = (keys.PARTS,)
    version = 1

    def __call__(self, sdf, grid, planes):
        return {keys.PARTS.name: single_part(np.asarray(sdf) < 0)}


def _graph_arrays(labels, graph) -> PartGraph:
    n = int(labels.max()) + 1 if labels.size and labels.max() >= 0 else 0
    voxels = np.bincount(labels[labels >= 0].ravel(), minlength=n).astype(np.int64)
    edges = sorted((min(u, v), max(u, v), d) for u, v, d in graph.edges(data=True))

    def col(name):
        return np.array([float(d.get(name, np.nan)) for _, _, d in edges], dtype=np.float64)

    return PartGraph(voxels=voxels, u=np.array([e[0] for e in edges], dtype=np.int64),
                     v=np.array([e[1] for e in edges], dtype=np.int64),
                     s_curv=col("s_curv"), s_vol=col("s_vol"), score=col("score"))


@dataclass(frozen=True)
class AdaptiveMerge(Stage):
    """Merge adjacent parts while beta S_curv + gamma S_vol > tau_m, best pair first.

    S_curv compares the SDF's mean curvature of the shape surface on both sides of the
    interface; see :func:`lightsq.geometry.merge.adaptive_merge`.
    """

    inputs = (keys.PARTS, keys.SDF, keys.GRID)
    outputs = (keys.MERGED_PARTS, keys.PART_GRAPH)
    version = 1

    beta: float = 0.4
    gamma: float = 0.6
    threshold: float = 0.7
    h_max: float = 10.0
    radius: float = 3.0
    sigma: float = 1.0

    def __call__(self, parts, sdf, grid):
        labels, graph = adaptive_merge(np.asarray(parts), np.asarray(sdf), grid, beta=self.beta,
                                       gamma=self.gamma, threshold=self.threshold,
                                       h_max=self.h_max, radius=self.radius, sigma=self.sigma)
        return {keys.MERGED_PARTS.name: labels, keys.PART_GRAPH.name: _graph_arrays(labels, graph)}


@dataclass(frozen=True)
class NoMerge(Stage):
    """Keep the split's parts as they are."""

    inputs = (keys.PARTS, keys.SDF, keys.GRID)
    outputs = (keys.MERGED_PARTS, keys.PART_GRAPH)
    version = 1

    def __call__(self, parts, sdf, grid):
        labels, graph = no_merge(np.asarray(parts))
        return {keys.MERGED_PARTS.name: labels, keys.PART_GRAPH.name: _graph_arrays(labels, graph)}
