"""A job's own numbers: peak memory per fresh process, time limits, failures that never raise."""

import resource
import sys
from pathlib import Path

from omegaconf import OmegaConf

from lightsq.bench.job import Measured, _failure_reason, execute, run_measured

ALLOCATE = "import numpy as np; a = np.ones({mb} * 2**20 // 8); a.sum()"


def test_peak_memory_is_each_jobs_own(tmp_path):
    big = run_measured([sys.executable, "-c", ALLOCATE.format(mb=400)], tmp_path / "big.log")
    small = run_measured([sys.executable, "-c", ALLOCATE.format(mb=1)], tmp_path / "small.log")
    assert big.returncode == small.returncode == 0
    assert big.peak_rss_mb > 400
    assert small.peak_rss_mb < 200  # the big job before it does not count
    # What a reused worker would report: the high-water mark of everything before.
    assert resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024 > 400


def test_a_job_over_its_time_limit_is_stopped(tmp_path):
    m = run_measured([sys.executable, "-c", "import time; time.sleep(60)"], tmp_path / "t.log",
                     timeout_s=0.5)
    assert m.timed_out and m.returncode < 0 and m.wall_s < 30
    assert "timed out after 0.5 s" in _failure_reason(m, None, tmp_path / "t.log", 0.5)


def test_failure_reasons_are_one_line(tmp_path):
    log = tmp_path / "run.log"
    log.write_text("Traceback...\n  boom\nValueError: the last line\n\n")
    assert _failure_reason(Measured(1, 1.0, 10.0), None, log, None) == "ValueError: the last line"
    assert "SIGKILL (out of memory?)" in _failure_reason(Measured(-9, 1.0, 900.0), None, log, None)
    assert _failure_reason(Measured(1, 1.0, 10.0), {"reason": "x.ply: empty file"}, log, None) == \
        "x.ply: empty file"


def test_a_job_that_cannot_start_is_a_failed_row(tmp_path):
    cfg = OmegaConf.create({"data": str(tmp_path), "mesh": "missing.ply", "exclude": [],
                            "pipeline": {"name": "carve"}, "bench": {}})
    (tmp_path / "m.ply").write_text("x")
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / "metrics.json").write_text("{}")  # left by an earlier sweep
    row = execute(cfg, run_dir, Path(tmp_path))
    assert row["status"] == "failed" and "missing.ply" in row["reason"]
    assert (run_dir / "row.json").is_file() and not (run_dir / "metrics.json").exists()
