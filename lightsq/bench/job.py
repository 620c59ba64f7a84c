"""One benchmark job (one mesh x one pipeline): the Hydra task function of ``lightsq-bench``.

The launcher (joblib, Ray, Submitit) calls :func:`run_bench_job` in one of its workers with
the job's composed config. The job's work runs in a *fresh child process*
(``python -m lightsq.bench.child``), for three reasons:

* **peak memory is the job's own.** ``ru_maxrss`` is a high-water mark for the life of a
  process: a reused joblib/Ray worker that once held a 3 GB job reports 3 GB for every job
  after it, and deltas of it are zero. A new interpreter per job starts from nothing; its
  peak is read from ``VmHWM`` (``/proc/<pid>/status``), the high-water mark of the address
  space it got at ``exec``. Not from the child's ``ru_maxrss`` (``wait4``, or the child's
  own ``getrusage``): Linux carries the *parent's* resident set at fork time over the exec
  into it, so every job would report at least its worker's size;
* **a crash is one failed row**, not a dead worker that takes the sweep down (a C++
  reader or renderer can abort the process; the OOM killer can end it);
* **a time limit** (``bench.timeout_s``) can stop a job cleanly.

The worker then writes ``row.json`` into the run folder and returns the row; it never
raises, so one bad mesh never stops the sweep (Hydra's sweeper re-raises a failed job).
This module stays light: launcher workers import it, and lightsq proper (open3d) is only
loaded by the child.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import signal
import subprocess
import sys
import time
import traceback
from dataclasses import dataclass
from pathlib import Path

from omegaconf import DictConfig, OmegaConf, open_dict

from lightsq.bench import resolvers  # noqa: F401  (registers lightsq.* resolvers in workers)
from lightsq.bench.meshes import mesh_path

log = logging.getLogger("lightsq.bench")


@dataclass(frozen=True)
class Measured:
    """How a child process ended: exit code (negative: the signal), wall time, peak RSS."""

    returncode: int
    wall_s: float
    peak_rss_mb: float
    timed_out: bool = False


def vm_hwm_mb(pid="self") -> float | None:
    """Peak resident set of a process since its ``exec`` (``VmHWM``), MB; ``None`` without
    ``/proc`` or once it has exited."""
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0  # kB
    except (OSError, ValueError, IndexError):
        return None
    return None


def maxrss_mb(usage) -> float:
    """Peak resident memory of a ``resource.getrusage`` record, MB (KiB on Linux, bytes
    on macOS)."""
    return usage.ru_maxrss / (1024.0 * 1024.0 if sys.platform == "darwin" else 1024.0)


def run_measured(args, log_path: Path, env=None, timeout_s: float | None = None) -> Measured:
    """Run ``args`` to completion; its stdout and stderr go to ``log_path``.

    The child's peak memory is its ``VmHWM``, polled while it runs (the value is a
    high-water mark, so the last poll before it exits holds the peak up to then); where
    there is no ``/proc``, ``wait4``'s ``ru_maxrss`` (which includes this process's size
    when it started the child).
    """
    t0 = time.perf_counter()
    with open(log_path, "ab") as out:
        proc = subprocess.Popen(args, stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                env=env)
    timed_out = False
    peak = None
    try:
        while True:
            hwm = vm_hwm_mb(proc.pid)  # before the reap: an exited child still has its numbers
            if hwm is not None:
                peak = hwm if peak is None else max(peak, hwm)
            pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
            if pid:
                break
            if timeout_s is not None and time.perf_counter() - t0 > timeout_s:
                timed_out = True
                proc.kill()
                _, status, usage = os.wait4(proc.pid, 0)
                break
            time.sleep(0.05)
    except BaseException:  # interrupted (Ctrl-C, the launcher cancelling): leave no orphan
        proc.kill()
        os.wait4(proc.pid, 0)
        raise
    proc.returncode = os.waitstatus_to_exitcode(status)  # reaped here, not by Popen
    return Measured(proc.returncode, time.perf_counter() - t0,
                    maxrss_mb(usage) if peak is None else peak, timed_out)


def _absolute(path, base: Path) -> str:
    return str((base / os.path.expanduser(str(path))).resolve())


def prepare(cfg: DictConfig, run_dir: Path, base: Path) -> tuple[DictConfig, Path]:
    """The lightsq config the child runs: the mesh's path as ``input``, absolute paths."""
    mesh = mesh_path(OmegaConf.to_container(cfg.data) if OmegaConf.is_list(cfg.data) else cfg.data,
                     str(cfg.mesh), base=base, exclude=list(cfg.get("exclude") or ()))
    job = OmegaConf.create(OmegaConf.to_container(cfg, resolve=True))
    with open_dict(job):
        job.input = str(mesh)
        job.cache.dir = _absolute(job.cache.dir, base)
        job.preview = False  # run_job's own preview: the child renders with bench.renderer
    return job, mesh


def _child_env(threads: int) -> dict:
    env = dict(os.environ)
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
        env[var] = str(threads)
    # The child must import this lightsq, whatever the worker's working directory.
    root = str(Path(__file__).resolve().parents[2])
    env["PYTHONPATH"] = os.pathsep.join([root, *filter(None, [env.get("PYTHONPATH")])])
    return env


def _failure_reason(m: Measured, outcome: dict | None, log_path: Path, timeout_s) -> str:
    if m.timed_out:
        return f"timed out after {timeout_s:g} s (bench.timeout_s)"
    if outcome and outcome.get("reason"):
        return outcome["reason"]
    if m.returncode < 0:
        name = signal.Signals(-m.returncode).name
        hint = " (out of memory?)" if -m.returncode == signal.SIGKILL else ""
        return f"job process killed by {name}{hint} at {m.peak_rss_mb:.0f} MB"
    lines = [ln for ln in log_path.read_text(errors="replace").splitlines() if ln.strip()]
    return lines[-1].strip() if lines else f"job process exited with status {m.returncode}"


#: Kept aside by :func:`_clear` as ``.prev.<name>``: the child reuses the old preview when
#: its key (primitives, input, size, labels) is unchanged, and the parent then removes them.
PREVIOUS = ("preview.png", "preview.key")


def _clear(run_dir: Path, keep=()) -> None:
    """Remove what an earlier sweep left in the run folder (nothing stale may survive a
    job that now fails), except Hydra's records of this job and the previous preview."""
    for entry in run_dir.iterdir():
        if entry.name in keep or entry.name == ".hydra":
            continue
        if entry.name in PREVIOUS:
            os.replace(entry, run_dir / f".prev.{entry.name}")
            continue
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry, ignore_errors=True)
        else:
            entry.unlink(missing_ok=True)


def execute(cfg: DictConfig, run_dir: Path, base: Path, pipeline: str | None = None, keep=()) -> dict:
    """Run one job in a child process and return its row (also written to ``row.json``).

    ``pipeline``: the job's label (the ``pipeline`` config choice; default
    ``cfg.pipeline.name``); ``keep``: names in ``run_dir`` to leave alone (Hydra's log).
    """
    bench = cfg.get("bench") or {}
    row = {"mesh": str(cfg.mesh), "pipeline": pipeline or str(cfg.pipeline.name), "status": "failed",
           "reason": "", "run_dir": str(run_dir), "started_at": time.time()}
    _clear(run_dir, keep=keep)
    try:
        job, mesh = prepare(cfg, run_dir, base)
        row["path"] = str(mesh)
        row["stages"] = [str(n.name) for n in job.pipeline.nodes]  # the order of the columns
        (run_dir / "job.yaml").write_text(OmegaConf.to_yaml(job))
        timeout = bench.get("timeout_s")
        args = [sys.executable, "-m", "lightsq.bench.child", str(run_dir)]
        m = run_measured(args, run_dir / "run.log", env=_child_env(int(bench.get("threads", 1))),
                         timeout_s=None if timeout is None else float(timeout))
        outcome_file = run_dir / "outcome.json"
        outcome = json.loads(outcome_file.read_text()) if outcome_file.is_file() else None
        row.update(wall_s=round(m.wall_s, 3), peak_rss_mb=round(m.peak_rss_mb, 1))
        if outcome and outcome.get("peak_rss_mb") is not None:
            row["peak_rss_mb"] = outcome["peak_rss_mb"]  # when the pipeline was done
        if outcome is not None and outcome.get("status") == "ok" and not m.timed_out:
            row.update(status="ok", preview=bool(outcome.get("preview")))
            if m.returncode != 0:  # died after the results were written (the renderer)
                row["reason"] = f"results written; then {_failure_reason(m, None, run_dir / 'run.log', timeout)}"
        else:
            row["reason"] = _failure_reason(m, outcome, run_dir / "run.log", timeout)
    except Exception as err:  # never raise: Hydra's sweeper would stop the whole sweep
        row["reason"] = f"{type(err).__name__}: {err}".splitlines()[0]
        log.debug("job failed before its process ran:\n%s", traceback.format_exc())
    for name in PREVIOUS:
        (run_dir / f".prev.{name}").unlink(missing_ok=True)
    row["finished_at"] = time.time()
    _write_json(run_dir / "row.json", row)
    return row


def _write_json(path: Path, obj) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(obj, indent=1, sort_keys=True) + "\n")
    os.replace(tmp, path)


def run_bench_job(cfg: DictConfig) -> dict:
    """Hydra task function: one (mesh, pipeline, budget) job of the sweep."""
    from hydra.core.hydra_config import HydraConfig

    hc = HydraConfig.get()
    run_dir = Path(hc.runtime.output_dir)
    from lightsq.bench.resolvers import label

    row = execute(cfg, run_dir, Path(hc.runtime.cwd),
                  pipeline=label(hc.runtime.choices.get("pipeline"), cfg.get("max_primitives")),
                  keep={f"{hc.job.name}.log"})
    status = row["status"] + (f": {row['reason']}" if row["reason"] else "")
    log.info("%s x %s: %s (%.1f s)", row["mesh"], row["pipeline"], status, row.get("wall_s") or 0.0)
    return row
