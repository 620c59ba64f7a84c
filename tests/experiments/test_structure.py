"""The structure benchmark's posed shapes: tilted, the structure holds (canonicalize)."""

import numpy as np

from experiments.structure import pose_rotation, pose_summary, posed_parts, score_shape

#: Small meshes and grid keep the four jobs to a few seconds each.
FAST = ["stage.voxelize.resolution=48"]


def test_posed_parts_turn_the_whole_shape():
    up, tilted = posed_parts("table", "upright"), posed_parts("table", "tilted")
    Q = pose_rotation("tilted")
    for (_, _, R0, t0), (_, _, R1, t1) in zip(up, tilted, strict=True):
        np.testing.assert_allclose(R1, Q @ R0)
        np.testing.assert_allclose(t1, Q @ t0)


def test_tilted_shapes_keep_the_upright_structure(tmp_path):
    overrides = [f"cache.dir={tmp_path / 'cache'}", *FAST]
    rows = [score_shape(name, "lightsq", tmp_path, overrides, pose, mesh_resolution=64)
            for name in ("table", "l_bracket", "dumbbell") for pose in ("upright", "tilted")]
    summary = pose_summary(rows)
    up, tilted = summary[("lightsq", "upright")], summary[("lightsq", "tilted")]
    assert tilted["pure"] >= 0.97
    assert tilted["least_covered"] == 1.0
    assert abs(tilted["N"] - up["N"]) <= 0.2 * up["N"]
