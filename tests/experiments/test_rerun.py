"""experiments.rerun: a full run, then a threshold rerun through the same cache."""

import pytest

from experiments import rerun

# Pruning after the fill (not inside its loop): a threshold change then reruns prune onwards.
# One block per merged part, so that the snowman has fill primitives to prune.
FAST = ["stage.voxelize.resolution=64", "stage.fill.prune_in_loop=false",
        "stage.block.split_below=0"]
DROP = ["prune.t_offcut=50", "prune.t_connector=50", "prune.t_main=50"]


def test_rerun_recomputes_prune_onwards_and_reports_its_share(snowman, tmp_path):
    path, cache = str(snowman), tmp_path / "cache"
    row = rerun.measure(path, cache, DROP, FAST)
    full, again = row["full"], row["rerun"]
    assert full["cache_hits"] == []
    assert set(again["seconds"]) - set(again["cache_hits"]) == {
        "prune", "refine_joint", "multiscale", "budget", "export", "evaluate"}
    assert again["N"] < full["N"]
    wall, stages = rerun.shares(row)
    assert wall == pytest.approx(again["wall_seconds"] / full["wall_seconds"])
    assert 0 < stages < 1 and 0 < wall < 1
    table = rerun.report([row])
    assert "| snowman.ply |" in table and "prune, refine_joint, multiscale, budget, export, evaluate" in table
    assert f"{100 * wall:.2f} % by wall" in table
    # A cache that already holds the run would make the "full" run a rerun too.
    with pytest.raises(ValueError, match="already holds stages of"):
        rerun.measure(path, cache, DROP, FAST)
    with pytest.raises(SystemExit):
        rerun.main([path, "--cache", str(cache)])
