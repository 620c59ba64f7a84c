"""The Hydra callback of ``lightsq-bench``: set-up and report around the multirun.

``on_multirun_start`` (in the launching process, before any job) works out the job list
from the sweep the way Hydra's basic sweeper will (``pipeline x mesh x budget``), refuses extra
sweep axes (their jobs would share run folders), writes ``bench.json`` and starts the
progress line. ``on_multirun_end`` stops it, gathers every job's row (a job that did not
report is a ``failed`` row) and writes the report; failed jobs are a warning, not an error:
the sweep exits 0.
"""

from __future__ import annotations

import json
import logging
import sys
import time
from pathlib import Path

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

from lightsq.bench import resolvers  # also registers the lightsq.* resolvers
from lightsq.bench.progress import Progress

log = logging.getLogger("lightsq.bench")
SWEPT = ("pipeline", "mesh", "max_primitives")


class BenchError(ValueError):
    """The sweep is not one lightsq-bench can report on; the message says why."""


def sweep_jobs(config: DictConfig) -> list[tuple[str, str]]:
    """``(label, mesh)`` for every job of the multirun, in launch order; the label is the
    pipeline, ``<pipeline>@K`` with a budget (:func:`lightsq.bench.resolvers.label`)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    params = [f"{k}={v}" for k, v in (config.hydra.sweeper.params or {}).items()]
    task = list(config.hydra.overrides.task)
    values: dict[str, list[str]] = {}
    for n, ov in enumerate(OverridesParser.create().parse_overrides(params + task)):
        key = ov.get_key_element()
        if key == "max_primitives" and n >= len(params) and config.get("budgets") is not None:
            # The command line's value would replace the swept list: every job at that one budget.
            raise BenchError("budgets=[...] and max_primitives=K both given: give one of them")
        if ov.is_sweep_override():
            if key not in SWEPT:
                raise BenchError(f"'{ov.input_line}': lightsq-bench sweeps meshes x pipelines x budgets only "
                                 "(a list value needs brackets, e.g. data=[a,b]; to compare "
                                 "settings, make a pipeline config or run the bench twice)")
            values[key] = [_text(v) for v in ov.sweep_iterator()]
        elif key in SWEPT:
            values[key] = [str(ov.value())]
    if not values.get("mesh"):
        raise BenchError("no meshes to sweep (hydra.sweeper.params.mesh is empty)")
    pipelines = values.get("pipeline") or [str(config.hydra.runtime.choices.pipeline)]
    budgets = values.get("max_primitives") or [str(config.get("max_primitives"))]
    return [(resolvers.label(p, k), m) for p in pipelines for k in budgets for m in values["mesh"]]


def _n(n: int, word: str) -> str:
    return f"{n} {word}" + ("" if n == 1 else "es" if word.endswith("sh") else "s")


def _text(value) -> str:
    from hydra.core.override_parser.types import QuotedString

    return value.text if isinstance(value, QuotedString) else str(value)


def _workers(config: DictConfig) -> str:
    target = str(config.hydra.launcher.get("_target_", "?")).rsplit(".", 1)[-1]
    launcher = {"JoblibLauncher": "joblib", "RayLauncher": "Ray", "LocalLauncher": "Submitit local",
                "SlurmLauncher": "SLURM (Submitit)"}.get(target, target)
    n = config.hydra.launcher.get("n_jobs")
    if launcher == "joblib":
        import os

        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
        n = cores if n in (None, -1) else n
        return f"joblib launcher, {n} workers"
    return f"{launcher} launcher"


class BenchReport(Callback):
    """Writes ``bench.json`` and the report of a ``lightsq-bench`` sweep."""

    def __init__(self, progress_interval_s: float = 1.0) -> None:
        self.progress_interval_s = float(progress_interval_s)
        self._state: dict = {}

    def __getstate__(self):  # launchers pickle the callbacks into their workers: no thread
        return {"progress_interval_s": self.progress_interval_s, "_state": {}}

    def on_multirun_start(self, config: DictConfig, **kwargs) -> None:
        out = Path(str(config.hydra.sweep.dir))
        jobs = sweep_jobs(config)
        pipelines = list(dict.fromkeys(p for p, _ in jobs))
        meshes = sorted({m for _, m in jobs})
        started = time.time()
        out.mkdir(parents=True, exist_ok=True)
        info = {"started_at": started, "pipelines": pipelines, "meshes": meshes,
                "jobs": [list(j) for j in jobs], "workers": _workers(config)}
        (out / "bench.json").write_text(json.dumps(info, indent=1) + "\n")
        print(f"lightsq-bench: {_n(len(meshes), 'mesh')} x {_n(len(pipelines), 'pipeline')} "
              f"({', '.join(pipelines)}) = {len(jobs)} jobs -> {out}", file=sys.stderr, flush=True)
        progress = Progress(out, len(jobs), started, self.progress_interval_s).start()
        self._state = {"out": out, "jobs": jobs, "pipelines": pipelines, "started": started,
                       "info": info, "progress": progress}

    def on_multirun_end(self, config: DictConfig, **kwargs) -> None:
        from lightsq.bench.report import collect, write_report

        st = self._state
        if not st:
            return
        st["progress"].stop()
        wall = time.time() - st["started"]
        bench = config.get("bench") or {}
        rows = collect(st["out"], st["jobs"], since=st["started"])
        report = write_report(st["out"], rows, st["pipelines"], wall_s=wall, workers=st["info"]["workers"],
                              plots=bool(bench.get("plots", True)),
                              contact_sheet=bool(bench.get("contact_sheet", True) and bench.get("preview", True)))
        st["info"].update(wall_s=round(wall, 3), finished_at=time.time(),
                          ok=len(rows) - len(report.failed), failed=len(report.failed))
        (st["out"] / "bench.json").write_text(json.dumps(st["info"], indent=1) + "\n")
        print(report.summary, flush=True)
        print("lightsq-bench: wrote " + ", ".join(sorted(report.files)) + f" in {st['out']}",
              file=sys.stderr, flush=True)
        if report.failed:
            print(f"lightsq-bench: warning: {len(report.failed)} of {len(rows)} jobs failed "
                  "(status 'failed' in results.csv):", file=sys.stderr)
            for r in report.failed:
                print(f"  {r['mesh']} x {r['pipeline']}: {r.get('reason')}", file=sys.stderr)
            sys.stderr.flush()
        self._state = {}
