"""lightsq.bench.rerun: a full run, then a threshold rerun through the same cache."""

import numpy as np
import open3d as o3d
import pytest

from lightsq import shapes
from lightsq.bench import rerun

FAST = ["stage.voxelize.resolution=64"]
DROP = ["stage.prune.t_offcut=50", "stage.prune.t_connector=50", "stage.prune.t_main=50"]


def _snowman(folder):
    v, f = shapes.union_mesh(shapes.snowman(), resolution=64)
    path = folder / "snowman.ply"
    o3d.io.write_triangle_mesh(str(path), o3d.geometry.TriangleMesh(
        o3d.utility.Vector3dVector(v), o3d.utility.Vector3iVector(f.astype(np.int32))))
    return str(path)


def test_rerun_recomputes_prune_onwards_and_reports_its_share(tmp_path):
    path, cache = _snowman(tmp_path), tmp_path / "cache"
    row = rerun.measure(path, cache, DROP, FAST)
    full, again = row["full"], row["rerun"]
    assert full["cache_hits"] == []
    assert set(again["seconds"]) - set(again["cache_hits"]) == {
        "prune", "multiscale", "export", "evaluate"}
    assert again["N"] < full["N"]
    wall, stages = rerun.shares(row)
    assert wall == pytest.approx(again["wall_seconds"] / full["wall_seconds"])
    assert 0 < stages < 1 and 0 < wall < 1
    table = rerun.report([row])
    assert "| snowman.ply |" in table and "prune, multiscale, export, evaluate" in table
    assert f"{100 * wall:.2f} % by wall" in table
    # A cache that already holds the run would make the "full" run a rerun too.
    with pytest.raises(ValueError, match="already holds stages of"):
        rerun.measure(path, cache, DROP, FAST)
    with pytest.raises(SystemExit):
        rerun.main([path, "--cache", str(cache)])
