"""Gather a sweep's run folders into ``results.csv``, ``summary.md``, ``plots/`` and
``contact_sheet.png``.

The ``lightsq-bench`` callback calls :func:`write_report` when the sweep ends; to rebuild
the report of a benchmark folder by hand (e.g. after an interrupted sweep)::

    python -m lightsq.bench.report OUT_DIR
"""

from __future__ import annotations

import json
import logging
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from lightsq.bench.meshes import slug
from lightsq.bench.results import missing_row, row_from_run, write_csv

log = logging.getLogger("lightsq.bench")


@dataclass(frozen=True)
class Report:
    """What :func:`write_report` produced."""

    rows: list[dict]
    pipelines: list[str]
    files: dict[str, Path]
    summary: str

    @property
    def failed(self) -> list[dict]:
        return [r for r in self.rows if r.get("status") != "ok"]


def run_dir_of(out_dir: Path, pipeline: str, mesh: str) -> Path:
    """Where a job's run folder is (``hydra.sweep.subdir`` in ``conf/bench.yaml``)."""
    return Path(out_dir) / "runs" / pipeline / slug(mesh)


def collect(out_dir: Path, jobs: Sequence[tuple[str, str]] | None = None,
            since: float | None = None) -> list[dict]:
    """The rows of ``jobs`` (``(pipeline, mesh)`` pairs), or of every run folder found.

    A job with no ``row.json``, or one older than ``since`` (left by an earlier sweep),
    gets a ``failed`` row saying it did not report.
    """
    out_dir = Path(out_dir)
    if jobs is None:
        found = sorted(p.parent for p in out_dir.glob("runs/*/*/row.json"))
        rows = [row_from_run(d, out_dir) for d in found]
        return sorted((r for r in rows if r), key=lambda r: (r["mesh"], r["pipeline"]))
    rows = []
    for pipeline, mesh in jobs:
        d = run_dir_of(out_dir, pipeline, mesh)
        row = row_from_run(d, out_dir)
        if row is None or (since is not None and (row.get("finished_at") or 0) < since):
            row = missing_row(mesh, pipeline, d.relative_to(out_dir).as_posix())
        rows.append(row)
    return sorted(rows, key=lambda r: (r["mesh"], r["pipeline"]))


def write_report(out_dir: Path, rows: list[dict], pipelines: Sequence[str], wall_s: float | None = None,
                 workers: str | None = None, plots: bool = True, contact_sheet: bool = True) -> Report:
    """Write every report file into ``out_dir``; a figure that fails is a warning only."""
    from lightsq.bench.summary import render

    out_dir = Path(out_dir)
    pipelines = list(pipelines) or sorted({r["pipeline"] for r in rows})
    files = {"results.csv": out_dir / "results.csv", "summary.md": out_dir / "summary.md"}
    write_csv(files["results.csv"], rows)
    text = render(rows, pipelines, wall_s=wall_s, workers=workers)
    files["summary.md"].write_text(text)
    if plots:
        try:
            from lightsq.bench.plots import write_plots

            write_plots(out_dir / "plots", rows, pipelines)
            files["plots"] = out_dir / "plots"
        except Exception as err:
            log.warning("plots not written: %s: %s", type(err).__name__, err)
    if contact_sheet:
        try:
            from lightsq.bench.sheet import write_contact_sheet

            if write_contact_sheet(out_dir / "contact_sheet.png", out_dir, rows, pipelines):
                files["contact_sheet.png"] = out_dir / "contact_sheet.png"
        except Exception as err:
            log.warning("contact sheet not written: %s: %s", type(err).__name__, err)
    return Report(rows, pipelines, files, text)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print("usage: python -m lightsq.bench.report OUT_DIR", file=sys.stderr)
        return 2
    out_dir = Path(argv[0])
    rows = collect(out_dir)
    if not rows:
        print(f"report: no run folders with a row.json under {out_dir}/runs", file=sys.stderr)
        return 1
    meta = out_dir / "bench.json"
    info = json.loads(meta.read_text()) if meta.is_file() else {}
    pipelines = [p for p in info.get("pipelines", []) if any(r["pipeline"] == p for r in rows)]
    report = write_report(out_dir, rows, pipelines, wall_s=info.get("wall_s"), workers=info.get("workers"))
    print(report.summary)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
