"""The budget node and the missed-volume report through a whole (small) pipeline run."""

import numpy as np
import pytest

from lightsq import app
from lightsq.api import load_config
from lightsq.errors import ConfigError
from lightsq.settings import check

LOW = ["cache.enabled=false", "stage.voxelize.resolution=32", "preview=false"]


@pytest.mark.parametrize("pipeline", ["carve", "mps"])
def test_budget_caps_n_and_evaluate_says_where_the_volume_went(pipeline):
    free = app.run_job(load_config(pipeline, LOW), None).metrics
    job = app.run_job(load_config(pipeline, LOW + ["max_primitives=1"]), None)
    capped = job.metrics
    assert free["N"] > 1 == capped["N"]
    for m in (free, capped):
        missed = m["missed"]
        assert np.isclose(sum(missed["by_cause"].values()), missed["total"])
        assert np.isclose(sum(missed["by_thickness"].values()), missed["total"])
        assert 0 < missed["total"] <= 1 - m["iou"]  # IoU <= |I & U| / |I|
    assert free["missed"]["by_cause"]["budget"] == 0
    assert capped["missed"]["by_cause"]["budget"] > 0
    assert ("clearance" in free["missed"]["by_cause"]) == (pipeline == "carve")
    assert "Missed" in app.summary(job) and "budget" in app.summary(job)


def test_max_primitives_must_be_at_least_one():
    with pytest.raises(ConfigError, match="max_primitives: must be at least 1"):
        check(load_config("carve", ["max_primitives=0"]))


@pytest.mark.parametrize("pipeline", ["carve", "mps"])
def test_evaluate_scores_the_check_grid_only_when_asked(pipeline):
    from lightsq.metrics.volume import check_grid_scores

    plain = app.run_job(load_config(pipeline, LOW), None).metrics
    result, mesh, *_ = app.execute(load_config(pipeline, LOW + ["stage.evaluate.check_resolution=45"]))
    a = result.artifacts
    metrics = a["metrics"]
    assert "check" not in plain
    assert metrics["iou"] == plain["iou"] and metrics["N"] == plain["N"]
    # The input mesh taken to the primitives' frame, its interior found on a 45^3 grid.
    assert metrics["check"] == check_grid_scores(
        a["sdf"], a["grid"], a["frame"].to_normalized(mesh.vertices), mesh.faces,
        a["primitives"], 45)
    assert 0.5 < metrics["check"]["iou"] != plain["iou"]
