"""Multiscale benchmark: refine the worst-fitting primitives of a run and measure.

    python -m experiments.multiscale MESH [MESH ...] [--k 3] [--override KEY=VALUE ...]

For each mesh: the ``lightsq`` pipeline without targets (served from the cache when it
holds the run), then the multiscale stage's own refinement of its ``targets=auto``
primitives, each region fitted once. Reports the IoU inside each refined region (at the
region's finer resolution, from the mesh) before and after, the candidate that won, and
global N / IoU / CD before and after, scored as the pipeline's evaluate node scores, and
the seconds the refinement took.
"""

from __future__ import annotations

import argparse
import time

from hydra.utils import instantiate

from lightsq.api import load_config
from lightsq.app import execute
from lightsq.metrics import score
from lightsq.stages import keys
from lightsq.stages.multiscale import replace_targets


def measure(mesh_path: str, k: int, overrides=()) -> dict:
    """One mesh: the run's metrics, and the refined primitives' metrics and report."""
    cfg = load_config("lightsq", [f"input={mesh_path}", f"stage.multiscale.k={k}", *overrides])
    result, mesh, _, _ = execute(cfg)
    art = result.artifacts
    stage = instantiate(cfg.stage.multiscale, _convert_="all", targets="auto")
    started = time.perf_counter()
    prims = tuple(art[keys.PRIMITIVES.name])
    found = stage.refinements(prims, mesh, art[keys.FRAME.name], art[keys.SDF.name],
                              art[keys.GRID.name])
    refined = replace_targets(prims, found)
    report = [{"id": i, "before": r.before, "after": r.after, "choice": r.choice,
               "n": len(r.primitives)} for i, r in found.items()]
    seconds = time.perf_counter() - started
    after = score(art[keys.REFERENCE.name], art[keys.SDF.name] < 0, refined,
                  art[keys.FRAME.name], art[keys.GRID.name])
    return {"mesh": mesh_path, "targets": report, "before": art[keys.METRICS.name],
            "after": after, "seconds": seconds}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("meshes", nargs="+")
    ap.add_argument("--k", type=int, default=3)
    ap.add_argument("--override", nargs="*", default=[], help="extra Hydra overrides")
    args = ap.parse_args(argv)
    for m in args.meshes:
        r = measure(m, args.k, args.override)
        b, a = r["before"], r["after"]
        print(f"{m}: N {b['N']} -> {a['N']}  IoU {b['iou']:.4f} -> {a['iou']:.4f}  "
              f"CD {b['cd']:.4f} -> {a['cd']:.4f}  ({r['seconds']:.1f} s)", flush=True)
        for t in r["targets"]:
            won = "kept" if t["choice"] is None else f"{t['choice']}, {t['n']} primitives"
            print(f"   primitive {t['id']}: local IoU {t['before']:.3f} -> {t['after']:.3f} "
                  f"({won})", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
