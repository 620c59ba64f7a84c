"""The process that does one benchmark job: ``python -m lightsq.bench.child RUN_DIR``.

Reads ``RUN_DIR/job.yaml`` (a plain lightsq config with ``input`` set), runs
:func:`lightsq.app.run_job` into ``RUN_DIR`` (``primitives.json``, ``primitives.glb``,
``metrics.json``), records its own peak memory, then renders ``preview.png`` (in a process
of its own, see :func:`lightsq.io.render.write_preview`; a cached rerun keeps the previous
preview when nothing it shows changed). What happened
goes to ``RUN_DIR/outcome.json``: ``{"status": "ok" | "failed", "reason", "peak_rss_mb",
"preview"}``; the log goes to stdout/stderr, which the parent sends to ``run.log``.

``peak_rss_mb`` is read as soon as the pipeline is done (:func:`peak_rss_mb`): the job's
own peak, without the preview's renderer.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import resource
import sys
import traceback
from pathlib import Path

log = logging.getLogger("lightsq")


def peak_rss_mb() -> float:
    """This job's peak resident set so far, MB: this process's since its exec (``VmHWM``;
    its ``ru_maxrss`` would include the worker that started it, see
    :mod:`lightsq.bench.job`), or that of a helper it forked and reaped (the mesh reader),
    if larger."""
    from lightsq.bench.job import maxrss_mb, vm_hwm_mb

    own = vm_hwm_mb()
    if own is None:
        own = maxrss_mb(resource.getrusage(resource.RUSAGE_SELF))
    return round(max(own, maxrss_mb(resource.getrusage(resource.RUSAGE_CHILDREN))), 1)


def _write(path: Path, outcome: dict) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(outcome, indent=1, sort_keys=True) + "\n")
    os.replace(tmp, path)


def run(run_dir: Path) -> int:
    from omegaconf import OmegaConf

    from lightsq.app import run_job, source_of
    from lightsq.errors import LightSQError
    from lightsq.io import load_mesh

    outcome_file = run_dir / "outcome.json"
    cfg = OmegaConf.load(run_dir / "job.yaml")
    bench = cfg.get("bench") or {}
    try:
        mesh, notes = load_mesh(cfg.input)
        for note in notes:
            log.warning("%s: %s", cfg.input, note)
        job = run_job(cfg, run_dir, mesh=mesh, source=source_of(Path(cfg.input)))
    except LightSQError as err:
        reason = str(err)
    except Exception as err:  # a bug or a library error: one line in the row, all here
        traceback.print_exc()
        reason = f"{type(err).__name__}: {err}"
    else:
        reason = None
    if reason is not None:
        lines = [ln for ln in reason.strip().splitlines() if ln.strip()] or ["unknown error"]
        _write(outcome_file, {"status": "failed", "reason": lines[0], "peak_rss_mb": peak_rss_mb()})
        log.error("%s", lines[0])
        return 1
    outcome = {"status": "ok", "reason": "", "peak_rss_mb": peak_rss_mb(), "preview": False}
    _write(outcome_file, outcome)  # the results stand even if rendering crashes below
    if bench.get("preview", True):
        outcome["preview"] = _preview(run_dir, cfg, bench, mesh, job, int(bench.get("preview_size", 256)))
        _write(outcome_file, outcome)
    return 0


def _preview(run_dir: Path, cfg, bench, mesh, job, size: int) -> bool:
    """Write ``preview.png``, or keep the previous sweep's when nothing it shows changed."""
    preview = run_dir / "preview.png"
    if preview.is_file():  # run_job wrote one already
        return True
    title = str(cfg.get("mesh") or Path(cfg.input).name)
    method = str(cfg.pipeline.name)
    digest = hashlib.sha256((run_dir / "primitives.json").read_bytes())
    digest.update(json.dumps([job.metrics.get("provenance", {}).get("input_sha256"), size, title,
                              method, str(bench.get("renderer", "raycast"))]).encode())
    key = digest.hexdigest()
    old_png, old_key = run_dir / ".prev.preview.png", run_dir / ".prev.preview.key"
    if old_png.is_file() and old_key.is_file() and old_key.read_text() == key:
        os.replace(old_png, preview)
        ok = True
        log.info("preview unchanged: kept")
    else:
        from lightsq.io.render import write_preview

        # The offscreen renderer runs in a process of its own: one that aborts (no Vulkan
        # driver does) must not take this job's results with it.
        ok = write_preview(preview, mesh, job.abstraction, size, title=title, method=method,
                           renderer=str(bench.get("renderer", "raycast")))
    if ok:
        (run_dir / "preview.key").write_text(key)
    return ok


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print("usage: python -m lightsq.bench.child RUN_DIR", file=sys.stderr)
        return 2
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    return run(Path(argv[0]))


if __name__ == "__main__":
    raise SystemExit(main())
