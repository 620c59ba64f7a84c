"""Side by side: this checkout against another source tree of lightsq, mesh by mesh.

    python -m lightsq.bench.compare --baseline ../lightsq-old MESH... [--pipeline lightsq]
        [--override KEY=VALUE ...]

``--baseline`` is a source tree (a checkout of an older commit, say); it runs with this
environment's packages. Each mesh runs once with each tree, alternating, each run a fresh
process without the stage cache, one at a time, so both see the same machine. Prints
per mesh the wall seconds (loading and every stage, as ``metrics.json`` counts them),
their ratio, IoU, N and peak resident memory (``VmHWM``, Linux) of both, and the medians.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from ..overrides import quote

_JOB = """
import importlib.abc, importlib.util, json, os, sys
from pathlib import Path

class _TreeConfigs(importlib.abc.MetaPathFinder):
    # The tree's own conf/ as lightsq.conf: an editable install maps the package to the
    # checkout it was installed from, whatever tree the code is imported from.
    def find_spec(self, name, path=None, target=None):
        if name != "lightsq.conf":
            return None
        conf = Path(os.environ["LIGHTSQ_COMPARE_TREE"]) / "conf"
        if not (conf / "__init__.py").is_file():  # an older tree finds its configs itself
            return None
        return importlib.util.spec_from_file_location(
            name, conf / "__init__.py", submodule_search_locations=[str(conf)])

if os.environ.get("LIGHTSQ_COMPARE_TREE"):
    sys.meta_path.insert(0, _TreeConfigs())
from lightsq.api import load_config
from lightsq.app import run_job
cfg = load_config(sys.argv[1], ["input=" + sys.argv[2], "cache.enabled=false", *sys.argv[3:]])
m = run_job(cfg, None).metrics
out = {k: m[k] for k in ("wall_seconds", "N", "iou", "cd", "overlap_rate")}
with open("/proc/self/status") as status:  # the job's peak resident set (Linux)
    out["peak_mb"] = next((int(l.split()[1]) / 1024 for l in status if l.startswith("VmHWM:")), None)
print(json.dumps(out))
"""


def run_one(tree: Path | None, pipeline: str, mesh: str, overrides=()) -> dict:
    """One job in a fresh process, importing lightsq from ``tree`` (None: this one)."""
    env = dict(os.environ)
    env.pop("LIGHTSQ_COMPARE_TREE", None)
    if tree is not None:
        env["LIGHTSQ_COMPARE_TREE"] = str(Path(tree).resolve())
        env["PYTHONPATH"] = os.pathsep.join([str(tree), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    # From a neutral folder: ``python -c`` puts its working folder first on the path.
    with tempfile.TemporaryDirectory(prefix="lightsq-compare-") as cwd:
        out = subprocess.run([sys.executable, "-c", _JOB, pipeline,
                              quote(str(Path(mesh).resolve())), *overrides],
                             env=env, cwd=cwd, capture_output=True, text=True, check=False)
    if out.returncode != 0:
        raise RuntimeError(f"{mesh}: the job failed: {out.stderr.strip().splitlines()[-1:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def _mb(run: dict) -> str:
    return "?" if run.get("peak_mb") is None else f"{run['peak_mb']:.0f}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("meshes", nargs="+")
    ap.add_argument("--baseline", type=Path, required=True, help="source tree to compare with")
    ap.add_argument("--pipeline", default="lightsq")
    ap.add_argument("--override", nargs="*", default=[], help="overrides of both runs")
    args = ap.parse_args(argv)
    if not (args.baseline / "lightsq" / "__init__.py").is_file():
        ap.exit(1, f"lightsq.bench.compare: {args.baseline}: not a lightsq source tree\n")
    ratios, base_s, new_s = [], [], []
    print("| mesh | baseline s | this s | ratio | IoU | N | peak MB |\n|---|---|---|---|---|---|---|")
    for mesh in args.meshes:
        try:
            b = run_one(args.baseline, args.pipeline, mesh, args.override)
            n = run_one(None, args.pipeline, mesh, args.override)
        except RuntimeError as err:
            ap.exit(1, f"lightsq.bench.compare: {err}\n")
        ratios.append(n["wall_seconds"] / b["wall_seconds"])
        base_s.append(b["wall_seconds"])
        new_s.append(n["wall_seconds"])
        print(f"| {Path(mesh).name} | {b['wall_seconds']:.2f} | {n['wall_seconds']:.2f} | "
              f"{ratios[-1]:.2f} | {b['iou']:.3f} → {n['iou']:.3f} | {b['N']} → {n['N']} | "
              f"{_mb(b)} → {_mb(n)} |", flush=True)
    print(f"\nmedian seconds {statistics.median(base_s):.2f} → {statistics.median(new_s):.2f} "
          f"(ratio of medians {statistics.median(new_s) / statistics.median(base_s):.2f}, "
          f"median ratio {statistics.median(ratios):.2f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
