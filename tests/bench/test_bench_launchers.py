"""The same sweep through the other launchers: Submitit (its local mode) and Ray (local)."""

import pytest

from lightsq.bench.results import read_csv


def _check(res, out, launcher_words):
    assert res.returncode == 0, res.stderr[-3000:]
    rows = read_csv(out / "results.csv")
    assert sorted(r["mesh"] for r in rows) == ["dumbbell.ply", "snowman.ply"]
    assert all(r["status"] == "ok" and r["N"] > 0 for r in rows)
    assert launcher_words in (out / "summary.md").read_text()


def test_submitit_local_sweep(procedural_meshes, run_bench, bench_cache, tmp_path):
    out = tmp_path / "out"
    res = run_bench([f"data={procedural_meshes}", "pipelines=[mps]", f"out={out}",
                     f"cache.dir={bench_cache}", "bench.preview=false",
                     "hydra/launcher=bench_submitit_local", "hydra.sweeper.max_batch_size=2"], tmp_path)
    _check(res, out, "Submitit local launcher")
    assert (out / ".submitit").is_dir()


def test_ray_sweep_on_a_local_instance(procedural_meshes, run_bench, bench_cache, tmp_path):
    pytest.importorskip("hydra_plugins.hydra_ray_launcher.ray_launcher")
    out = tmp_path / "out"
    # ray.init(num_cpus=2) on this machine: the launcher starts a local Ray instance.
    res = run_bench([f"data={procedural_meshes}", "pipelines=[mps]", f"out={out}",
                     f"cache.dir={bench_cache}", "bench.preview=false",
                     "hydra/launcher=bench_ray", "hydra.launcher.ray.init.num_cpus=2"], tmp_path)
    _check(res, out, "Ray launcher")
    assert "Started a local Ray instance" in res.stderr + res.stdout
