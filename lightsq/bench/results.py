"""Benchmark rows: one per (mesh, pipeline) job, read from the run folders, to ``results.csv``.

A row joins the job's ``row.json`` (status, reason, wall time, peak memory: written by
:mod:`lightsq.bench.job`) with its ``metrics.json`` (written by the pipeline). Columns:

``mesh, pipeline, status, reason``, then every metric of ``metrics.json`` (``N, iou,
overlap_rate, cd, emd`` first, then any other, nested ones as ``a.b``), ``seconds`` (the
job's :func:`lightsq.app.run_job` wall time: mesh loading and every stage), one
``seconds.<stage>`` per stage, ``wall_s`` (the job process's wall time, interpreter start
and preview included), ``peak_rss_mb`` (the job's own peak resident memory until its
pipeline was done: see :mod:`lightsq.bench.job`), ``cached_stages`` / ``n_stages`` / ``cache_hits`` (stages served from the stage cache),
``preview`` and ``run_dir`` (relative to the benchmark folder).
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

#: The paper's metrics, in Table 1's order of interest; other metrics follow them.
MAIN_METRICS = ("N", "iou", "overlap_rate", "cd", "emd")
_NOT_METRICS = {"seconds", "cache_hits", "wall_seconds", "provenance"}
_HEAD = ("mesh", "pipeline", "status", "reason")
_TAIL = ("wall_s", "peak_rss_mb", "cached_stages", "n_stages", "cache_hits", "preview", "run_dir")


def _flatten(prefix: str, value, out: dict) -> None:
    if isinstance(value, dict):
        for k, v in value.items():
            _flatten(f"{prefix}.{k}", v, out)
    elif isinstance(value, (list, tuple)):
        out[prefix] = json.dumps(value)
    else:
        out[prefix] = value


def row_from_run(run_dir: Path, out_dir: Path) -> dict | None:
    """The row of one run folder, or ``None`` when the job never reported."""
    run_dir = Path(run_dir)
    if not (run_dir / "row.json").is_file():
        return None
    raw = json.loads((run_dir / "row.json").read_text())
    row = {k: raw.get(k) for k in _HEAD}
    row.update({k: raw.get(k) for k in ("wall_s", "peak_rss_mb", "preview")})
    row["started_at"], row["finished_at"] = raw.get("started_at"), raw.get("finished_at")
    try:
        row["run_dir"] = run_dir.resolve().relative_to(Path(out_dir).resolve()).as_posix()
    except ValueError:
        row["run_dir"] = str(run_dir)
    metrics_file = run_dir / "metrics.json"
    if raw.get("status") == "ok" and metrics_file.is_file():
        metrics = json.loads(metrics_file.read_text())
        for key, value in metrics.items():
            if key not in _NOT_METRICS:
                _flatten(key, value, row)
        row["seconds"] = metrics.get("wall_seconds")
        seconds = metrics.get("seconds") or {}
        order = [s for s in raw.get("stages") or () if s in seconds]  # pipeline order
        for stage in order + sorted(set(seconds) - set(order)):
            row[f"seconds.{stage}"] = seconds[stage]
        hits = list(metrics.get("cache_hits") or ())
        row.update(cached_stages=len(hits), n_stages=len(metrics.get("seconds") or {}),
                   cache_hits=";".join(hits))
    return row


def missing_row(mesh: str, pipeline: str, run_dir: str) -> dict:
    """The row of a job that left no ``row.json`` (its launcher lost it)."""
    return {"mesh": mesh, "pipeline": pipeline, "status": "failed",
            "reason": "no result: the job did not report (see its run folder's logs)",
            "run_dir": run_dir}


def columns(rows) -> list[str]:
    """Column order: head, main metrics, other metrics, seconds, per-stage seconds, tail."""
    seen: dict[str, None] = {}
    for r in rows:
        seen.update(dict.fromkeys(r))
    skip = set(_HEAD) | set(_TAIL) | {"started_at", "finished_at", "seconds"}
    stages = [k for k in seen if k.startswith("seconds.")]
    others = sorted(k for k in seen if k not in skip and k not in MAIN_METRICS and k not in stages)
    return [*_HEAD, *[m for m in MAIN_METRICS if m in seen], *others,
            *(["seconds"] if "seconds" in seen else []), *stages, *_TAIL]


def write_csv(path: Path, rows) -> list[str]:
    """Write ``results.csv`` (floats in full precision); returns the columns."""
    cols = columns(rows)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in cols})
    return cols


def read_csv(path: Path) -> list[dict]:
    """Rows of a ``results.csv``, numbers parsed (empty cells are ``None``)."""
    with open(path, newline="") as f:
        return [{k: _parse(v) for k, v in r.items()} for r in csv.DictReader(f)]


def _parse(v: str):
    if v == "":
        return None
    for kind in (int, float):
        try:
            return kind(v)
        except ValueError:
            pass
    return {"True": True, "False": False}.get(v, v)


def finite(values) -> list[float]:
    """The finite numbers among ``values``."""
    out = []
    for v in values:
        if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v):
            out.append(float(v))
    return out
