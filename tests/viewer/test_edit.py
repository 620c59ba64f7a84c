"""Editing a run: validation, the new run folder and its metrics, the edit API."""

from __future__ import annotations

import copy
import json
import shutil
import threading

import numpy as np
import pytest

import lightsq
from lightsq.io import load_primitives
from lightsq.viewer.edit import EditError, edit, edited_primitives
from lightsq.viewer.runs import RunFolder, refine
from lightsq.viewer.server import MAX_EDIT_BODY

from test_server import request, snapshot


@pytest.fixture()
def run_dir(small_run, tmp_path):
    """A copy of the small run (same input and stage cache), so edits land in tmp_path."""
    out = tmp_path / "run"
    shutil.copytree(small_run, out)
    return out


def records(run):
    return json.loads((run / "primitives.json").read_text())["primitives"]


def post_edit(port, body, run=0, headers=None):
    headers = {"Content-Type": "application/json", **(headers or {})}
    status, _, raw = request(port, "POST", f"/api/runs/{run}/edit", body, headers)
    return status, json.loads(raw)


ROTATION = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]  # 90° about z


def test_lightsq_edit_saves_the_edits_as_a_new_run_with_recomputed_metrics(run_dir):
    before = snapshot(run_dir)
    old = records(run_dir)
    old_metrics = json.loads((run_dir / "metrics.json").read_text())
    edited = copy.deepcopy(old[:-1])  # the last one deleted
    edited[0]["scale"] = [a * 1.5 for a in edited[0]["scale"]]
    edited[0]["shape"] = [0.5, 1.2]
    edited[1]["rotation"] = ROTATION
    copy_of_1 = {k: v for k, v in copy.deepcopy(old[1]).items() if k != "id"}  # ids are optional
    copy_of_1["translation"][0] += 0.2
    edited.append(copy_of_1)

    new = lightsq.edit(run_dir, edited)

    assert new == run_dir.parent / "run_edit1"
    prims = load_primitives(new / "primitives.json").primitives
    assert [p.id for p in prims] == list(range(len(edited)))
    assert prims[0].scale == pytest.approx(edited[0]["scale"]) and prims[0].shape == (0.5, 1.2)
    np.testing.assert_allclose(prims[1].R, ROTATION)
    assert prims[-1].translation == pytest.approx(copy_of_1["translation"])
    metrics = json.loads((new / "metrics.json").read_text())
    assert metrics["N"] == len(edited)
    for key in ("iou", "overlap_rate", "cd", "emd"):
        assert np.isfinite(metrics[key]) and metrics[key] != old_metrics[key], key
    # The grid and SDF and the input's samples come from the run's stage cache.
    assert {"voxelize", "reference"} <= set(metrics["cache_hits"])
    # The fill is never recomputed: the missed-volume report reads its history, cached.
    assert "fill" not in metrics["seconds"] or "fill" in metrics["cache_hits"]
    for name in ("primitives.glb", "parts.glb", "primitives.usda"):
        assert (new / name).stat().st_size > 0 and (new / name).read_bytes() != (run_dir / name).read_bytes()
    assert json.loads((new / ".hydra" / "edit.json").read_text())["from"] == str(run_dir)
    assert snapshot(run_dir) == before
    # An edited run is edited again from its own primitives; the original gets _edit2.
    again = lightsq.edit(new, records(new)[:2])
    assert again.name == "run_edit1_edit1" and len(load_primitives(again / "primitives.json").primitives) == 2
    assert lightsq.edit(run_dir, old).name == "run_edit2"


def test_saving_the_run_unchanged_reproduces_its_metrics(run_dir):
    new = lightsq.edit(run_dir, load_primitives(run_dir / "primitives.json").primitives)
    old, now = (json.loads((d / "metrics.json").read_text()) for d in (run_dir, new))
    for key in ("N", "iou", "overlap_rate", "cd", "emd"):
        assert now[key] == pytest.approx(old[key], rel=1e-12), key
    assert (new / "primitives.json").read_bytes() == (run_dir / "primitives.json").read_bytes()


def _bad(field, value, index=0):
    def change(recs):
        if field == "extra":
            recs[index]["colour"] = "red"
        else:
            recs[index][field] = value
    return change


BAD = {
    "negative scale": (_bad("scale", [-0.1, 0.2, 0.2]), "primitives[0].scale[0]: must be > 0"),
    "NaN": (_bad("translation", [float("nan"), 0.0, 0.0]), "primitives[0].translation[0]: must be a finite number"),
    "not orthonormal": (_bad("rotation", [[1.0, 0.1, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),
                        "primitives[0].rotation: not orthonormal"),
    "reflection": (_bad("rotation", [[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]), "determinant is -1"),
    "unknown field": (_bad("extra", None), "primitives[0]: unknown key 'colour'"),
    "ε out of range": (_bad("shape", [0.05, 1.0]), "primitives[0].shape[0]: must be within [0.1, 1.9]"),
    "bad id": (_bad("id", -3), "primitives[0].id: must be a non-negative integer"),
}


@pytest.mark.parametrize("name", BAD)
def test_invalid_primitives_are_refused_with_the_first_problem(run_dir, name):
    change, message = BAD[name]
    recs = records(run_dir)
    change(recs)
    with pytest.raises(EditError) as err:
        lightsq.edit(run_dir, recs)
    assert err.value.status == 400 and message in str(err.value)
    assert [p.name for p in run_dir.parent.iterdir() if "_edit" in p.name] == []


def test_no_primitives_at_all_is_refused():
    frame = lightsq.Frame((0.0, 0.0, 0.0), 1.0)
    for empty in ([], None, {"a": 1}):
        with pytest.raises(EditError, match="non-empty list"):
            edited_primitives(empty, frame)


def test_an_edit_of_a_run_whose_input_changed_is_refused(run_dir):
    (run_dir / "metrics.json").write_text(json.dumps({"provenance": {"input_sha256": "0" * 64}}))
    with pytest.raises(EditError) as err:
        lightsq.edit(run_dir, records(run_dir))
    assert err.value.status == 409 and "has changed since the run" in str(err.value)


# --------------------------------------------------------------------------- the API


def _body(recs):
    return json.dumps({"primitives": recs})


def test_the_edit_api_refuses_invalid_primitives_with_400_and_writes_nothing(serve, run_dir):
    before = snapshot(run_dir)
    s = serve(run_dir)
    for name in ("negative scale", "not orthonormal", "unknown field"):
        recs = records(run_dir)
        BAD[name][0](recs)
        status, answer = post_edit(s.port, _body(recs))
        assert status == 400 and BAD[name][1] in answer["error"], name
    # NaN is not JSON: refused as it is read, with the reason.
    nan_body = json.dumps({"primitives": records(run_dir)}).replace(
        json.dumps(records(run_dir)[0]["translation"][0]), "NaN", 1)
    status, answer = post_edit(s.port, nan_body)
    assert status == 400 and "NaN is not a finite number" in answer["error"]
    status, answer = post_edit(s.port, json.dumps({"primitives": records(run_dir), "more": 1}))
    assert status == 400 and "edit expects a JSON body" in answer["error"]
    status, answer = post_edit(s.port, '{"primitives": [[[[[[1]]]]]]}')
    assert status == 400 and "nested deeper than 5" in answer["error"]
    # Refused on its Content-Length, before a byte of it is read.
    status, _, raw = request(s.port, "POST", "/api/runs/0/edit", None,
                             {"Content-Type": "application/json", "Content-Length": str(MAX_EDIT_BODY + 1)})
    assert status == 400 and "too large" in json.loads(raw)["error"]
    status, _, _ = request(s.port, "GET", "/api/runs/0/edit")
    assert status == 405
    status, answer = post_edit(s.port, _body(records(run_dir)), headers={"Origin": "http://evil.example"})
    assert status == 403
    assert snapshot(run_dir) == before
    assert [p.name for p in run_dir.parent.iterdir() if "_edit" in p.name] == []


def test_the_edit_api_saves_a_new_run_lists_its_lineage_and_allows_one_at_a_time(serve, run_dir):
    release, entered = threading.Event(), threading.Event()

    def slow_edit(run, prims, on_folder=None):
        entered.set()
        assert release.wait(30)
        return edit(run, prims, on_folder=on_folder)

    s = serve(run_dir, edit=slow_edit)
    recs = records(run_dir)
    recs[0]["scale"] = [a * 2 for a in recs[0]["scale"]]
    first = {}
    worker = threading.Thread(target=lambda: first.update(zip(("status", "answer"), post_edit(s.port, _body(recs)))))
    worker.start()
    try:
        assert entered.wait(30)
        status, answer = post_edit(s.port, _body(recs))
        assert status == 409 and "already running" in answer["error"]
    finally:
        release.set()
        worker.join(120)
    assert first["status"] == 200, first
    answer = first["answer"]
    assert answer["index"] == 1 and answer["name"] == "run_edit1" and answer["parent"] == 0
    assert answer["info"]["parent"] == str(run_dir)
    assert answer["info"]["metrics"][0] == {"key": "N", "label": "N", "value": len(recs)}
    runs = json.loads(request(s.port, "GET", "/api/runs")[2])["runs"]
    assert [(r["name"], r["parent"]) for r in runs] == [("run", None), ("run_edit1", 0)]
    assert load_primitives(run_dir.parent / "run_edit1" / "primitives.json").primitives[0].scale == pytest.approx(recs[0]["scale"])


def test_an_edited_run_is_refined_from_its_edited_primitives(multiscale_run, split_job):
    recs = records(multiscale_run)
    recs[1]["translation"][2] += 0.1
    edited = edit(RunFolder.open(multiscale_run), recs, run_job=split_job)
    assert edited.edited() and all(p["refinable"] for p in edited.info()["primitives"])
    refined = refine(edited, 1, run_job=split_job)
    prims = load_primitives(refined.path / "primitives.json").primitives
    assert len(prims) == len(recs) + 1
    # The two halves of the *edited* primitive 1, in its place.
    assert [p.stage for p in prims[1:3]] == ["multiscale", "multiscale"]
    assert np.mean([p.t for p in prims[1:3]], axis=0) == pytest.approx(recs[1]["translation"])
    assert refined.config().stage.multiscale.targets == [1]
    given = load_primitives(refined.path / ".hydra" / "given" / "pruned_primitives.json").primitives
    assert [p.translation for p in given] == [tuple(r["translation"]) for r in recs]
