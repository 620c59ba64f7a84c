"""run_job: what its clock counts."""

import time

from lightsq import app
from lightsq.api import load_config


def test_wall_seconds_leave_out_building_the_stage_graph(monkeypatch):
    # Building the graph imports the stage modules on first use in a process, which later
    # jobs do not pay; the job's clock starts after it.
    real = app.build_pipeline

    def slow(cfg, given=()):
        time.sleep(0.5)
        return real(cfg, given)

    monkeypatch.setattr(app, "build_pipeline", slow)
    cfg = load_config("carve", ["cache.enabled=false", "stage.voxelize.resolution=32"])
    started = time.perf_counter()
    job = app.run_job(cfg, None)
    total = time.perf_counter() - started
    assert 0 < job.metrics["wall_seconds"] <= total - 0.5
    assert job.metrics["wall_seconds"] >= sum(job.metrics["seconds"].values())


def test_given_artifacts_leave_out_their_producers_and_what_only_they_need():
    cfg = load_config("carve")
    # The fill's and the budget's outputs given: both nodes, and nothing else, drop out.
    given = ("primitives", "unbudgeted_primitives", "fill_history")
    assert {n.name for n in app.build_pipeline(cfg, given)} == {
        "canonicalize", "voxelize", "orient", "export", "reference", "evaluate"}
    # The primitives alone: the budget drops out, the fill stays (evaluate reads it).
    lightsq_cfg = load_config("lightsq")
    names = {n.name for n in app.build_pipeline(lightsq_cfg, ("primitives",))}
    assert "budget" not in names and "fill" in names
    assert len(app.build_pipeline(cfg)) == len(cfg.pipeline.nodes)


def test_a_mesh_handed_over_without_its_file_still_has_provenance():
    from lightsq.io import load_mesh

    cfg = load_config("carve", ["cache.enabled=false", "stage.voxelize.resolution=24"])
    mesh, _ = load_mesh(app.SAMPLE_MESH)
    bare = app.run_job(cfg, None, mesh=mesh).metrics["provenance"]
    named = app.run_job(cfg, None, mesh=mesh, source=app.source_of(app.SAMPLE_MESH)).metrics["provenance"]
    assert bare["input"] is None and bare["input_sha256"] is None
    assert bare["mesh_key"] == named["mesh_key"] and bare["pipeline"] == "carve"
    assert named["input"] == str(app.SAMPLE_MESH)
    assert named["input_sha256"] == app.mesh_file_hash(app.SAMPLE_MESH)
    assert bare["versions"]["numpy"] not in ("", "unknown")
