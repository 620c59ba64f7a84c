"""lightsq-bench end to end: 2 procedural meshes + 1 broken file x carve, mps (joblib).

The sweep runs twice into the same folder; the second is served from the stage cache.
"""

import json
import math
import re
import shutil
import statistics

import pytest

from lightsq.bench.results import MAIN_METRICS, read_csv

# Its tests share module-scoped runs: one worker takes them all (pytest-xdist).
pytestmark = pytest.mark.xdist_group("bench_sweep")

PIPELINES = ["carve", "mps"]
STAGES = ["canonicalize", "voxelize", "orient", "fill", "budget", "export", "reference", "evaluate"]
PLOTS = ["box_cd.png", "box_emd.png", "box_iou.png", "box_overlap_rate.png", "box_N.png",
         "seconds_per_stage.png", "n_vs_iou.png"]


@pytest.fixture(scope="module")
def sweep(procedural_meshes, run_bench, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("sweep")
    data = tmp / "data"
    shutil.copytree(procedural_meshes, data)
    (data / "broken.ply").write_text("this is not a mesh\n" * 10)
    (data / "notes.txt").write_text("not a mesh file: ignored\n")
    args = [f"data={data}", "pipelines=[carve,mps]", f"out={tmp / 'out'}", f"cache.dir={tmp / 'cache'}"]
    first = run_bench(args, tmp)
    assert first.returncode == 0, first.stderr[-3000:]
    out = tmp / "out"
    snapshot = {"rows": read_csv(out / "results.csv"), "summary": (out / "summary.md").read_text(),
                "metrics": {p.parent.relative_to(out).as_posix(): json.loads(p.read_text())
                            for p in out.glob("runs/*/*/metrics.json")}}
    second = run_bench(args, tmp)
    return {"out": out, "first": first, "second": second, "first_rows": snapshot["rows"],
            "first_summary": snapshot["summary"], "first_metrics": snapshot["metrics"]}


def _ok(rows):
    return [r for r in rows if r["status"] == "ok"]


def test_sweep_writes_every_file(sweep):
    first = sweep["first"]
    assert first.returncode == 0, first.stderr[-3000:]
    out = sweep["out"]
    for name in ("results.csv", "summary.md", "contact_sheet.png", "bench.json", "multirun.yaml"):
        assert (out / name).is_file(), name
    for name in PLOTS:
        assert (out / "plots" / name).is_file(), name
    for p in PIPELINES:
        for mesh in ("snowman.ply", "dumbbell.ply"):
            run = out / "runs" / p / mesh
            for name in ("primitives.json", "primitives.glb", "metrics.json", "row.json", "run.log"):
                assert (run / name).is_file(), (p, mesh, name)


def test_every_runs_metrics_carry_provenance(sweep):
    import hashlib

    for name, metrics in sweep["first_metrics"].items():
        prov = metrics["provenance"]
        mesh = prov["input"]
        assert mesh.endswith(name.split("/")[-1]), name
        with open(mesh, "rb") as fh:
            assert prov["input_sha256"] == hashlib.sha256(fh.read()).hexdigest(), name
        assert prov["pipeline"] == name.split("/")[1] and prov["mesh_key"], name
        assert prov["versions"]["lightsq"] and prov["seed"] == 0, name


def test_results_have_one_row_per_job_and_the_right_columns(sweep):
    rows = sweep["first_rows"]
    assert sorted((r["mesh"], r["pipeline"]) for r in rows) == sorted(
        (m, p) for m in ("broken.ply", "dumbbell.ply", "snowman.ply") for p in PIPELINES)
    cols = list(rows[0])
    assert cols[:4] == ["mesh", "pipeline", "status", "reason"]
    assert cols[4:9] == list(MAIN_METRICS)
    stage_cols = [c for c in cols if c.startswith("seconds.")]
    assert stage_cols == [f"seconds.{s}" for s in STAGES]  # pipeline order
    for c in ("seconds", "wall_s", "peak_rss_mb", "cached_stages", "run_dir"):
        assert c in cols, c
    assert len(_ok(rows)) == 4


def test_numbers_match_each_runs_metrics_json(sweep):
    for row in _ok(sweep["first_rows"]):
        metrics = sweep["first_metrics"][row["run_dir"]]
        for key in MAIN_METRICS:
            assert row[key] == metrics[key], (row["mesh"], row["pipeline"], key)
        # The benchmark scores every job on the check grid too (FAST's 30^3 here).
        assert metrics["check"]["resolution"] == 30 and 0 < metrics["check"]["iou"] <= 1
        assert row["check.iou"] == metrics["check"]["iou"]
        for stage, sec in metrics["seconds"].items():
            assert row[f"seconds.{stage}"] == sec
        assert row["seconds"] == metrics["wall_seconds"]
        assert row["cached_stages"] == len(metrics["cache_hits"])
        # The job's own peak: a fresh interpreter with lightsq loaded, not a worker's history.
        assert 50 < row["peak_rss_mb"] < 4000


def test_broken_mesh_is_a_failed_row_and_a_warning(sweep):
    first = sweep["first"]
    failed = [r for r in sweep["first_rows"] if r["status"] != "ok"]
    assert sorted(r["pipeline"] for r in failed) == PIPELINES
    for r in failed:
        assert r["mesh"] == "broken.ply"
        assert "broken.ply" in r["reason"] and "\n" not in r["reason"]
        assert r["N"] is None
    assert "warning: 2 of 6 jobs failed" in first.stderr
    assert "Traceback" not in first.stderr
    assert "## Failed jobs" in sweep["first_summary"]


def test_progress_shows_jobs_done_and_time(sweep):
    lines = [ln for ln in sweep["first"].stderr.splitlines() if "jobs done" in ln]
    assert lines and re.search(r"6/6 jobs done, 2 failed, \d+:\d\d:\d\d elapsed", lines[-1])
    assert "0/6 jobs done" in lines[0]


def _table(summary: str, pipelines):
    """The first table's cells by pipeline."""
    rows = {}
    for line in summary.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if cells and cells[0] in pipelines and cells[0] not in rows:
            rows[cells[0]] = cells[1:]
    return rows


def test_summary_is_table_1_with_the_best_values_bold(sweep):
    rows, summary = sweep["first_rows"], sweep["first_summary"]
    assert ("| Pipeline | CD ↓ | EMD ↓ | Voxel-IoU ↑ | OR ↓ | IoU check ↑ | OR check ↓ | N̄ | "
            "median s ↓ | meshes |") in summary
    table = _table(summary, PIPELINES)
    spec = [("cd", "{:.4f}", min, statistics.fmean), ("emd", "{:.4f}", min, statistics.fmean),
            ("iou", "{:.3f}", max, statistics.fmean), ("overlap_rate", "{:.3f}", min, statistics.fmean),
            ("check.iou", "{:.3f}", max, statistics.fmean),
            ("check.overlap_rate", "{:.3f}", min, statistics.fmean),
            ("N", "{:.1f}", None, statistics.fmean), ("seconds", "{:.1f}", min, statistics.median)]
    for j, (key, fmt, best_of, agg) in enumerate(spec):
        shown = {p: fmt.format(agg([r[key] for r in _ok(rows) if r["pipeline"] == p])) for p in PIPELINES}
        best = None if best_of is None else best_of(float(v) for v in shown.values())
        for p in PIPELINES:
            bold = best is not None and math.isclose(float(shown[p]), best)
            assert table[p][j] == (f"**{shown[p]}**" if bold else shown[p]), (key, p, table[p][j])
    assert table["carve"][-1] == "2/3" and table["mps"][-1] == "2/3"
    # The duration reads "12.3 s" or, on a loaded machine, "1 min 02 s".
    assert re.search(r"Wall time (\d+ min \d\d s|[\d.]+ s), [\d.]+ meshes per hour "
                     r"\(joblib launcher, \d+ workers\)", summary)


def test_contact_sheet_has_a_row_per_mesh_and_a_column_per_pipeline(sweep):
    from PIL import Image

    with Image.open(sweep["out"] / "contact_sheet.png") as im:
        w, h = im.size
    assert w == 256 * (1 + len(PIPELINES)) and (h - 28) == 256 * 3
    for r in _ok(sweep["first_rows"]):
        assert r["preview"] is True
        with Image.open(sweep["out"] / r["run_dir"] / "preview.png") as im:
            assert im.size == (512, 256)


def test_rerun_is_served_from_the_cache(sweep):
    second = sweep["second"]
    assert second.returncode == 0, second.stderr[-3000:]
    rows = read_csv(sweep["out"] / "results.csv")
    ok = _ok(rows)
    assert len(ok) == 4
    for r in ok:
        assert r["cached_stages"] == r["n_stages"] == len(STAGES), (r["mesh"], r["pipeline"])
        assert r["cache_hits"] == ";".join(STAGES)
    summary = (sweep["out"] / "summary.md").read_text()
    assert "Stage cache: 4 of 4 finished jobs were served entirely from the cache" in summary
    before = {(r["mesh"], r["pipeline"]): r for r in _ok(sweep["first_rows"])}
    for r in ok:
        for key in MAIN_METRICS:
            assert r[key] == before[(r["mesh"], r["pipeline"])][key]
    assert "warning: 2 of 6 jobs failed" in second.stderr
