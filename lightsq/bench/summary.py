"""``summary.md``: the paper's Table 1 layout for the benchmark's pipelines.

One line per pipeline: mean CD, EMD, Voxel-IoU, OR, the two on the check grid
(``stage.evaluate.check_resolution``; "–" without it) and N̄ over the meshes it
finished, and the median seconds per mesh. The best value of each column is bold (ties:
every cell that shows the best value), except N̄, which the paper does not rank ("a small N̄
simply indicates underfitting"); seconds are ranked, lower is better. Numbers are shown as
Table 1 shows them: CD and EMD with 4 decimals, IoU and OR with 3, N̄ with 1.
"""

from __future__ import annotations

import statistics
from collections.abc import Sequence

from lightsq.bench.results import finite

#: (column title, row key, aggregate, format, better: "min" | "max" | None)
COLUMNS = (
    ("CD ↓", "cd", "mean", "{:.4f}", "min"),
    ("EMD ↓", "emd", "mean", "{:.4f}", "min"),
    ("Voxel-IoU ↑", "iou", "mean", "{:.3f}", "max"),
    ("OR ↓", "overlap_rate", "mean", "{:.3f}", "min"),
    ("IoU check ↑", "check.iou", "mean", "{:.3f}", "max"),
    ("OR check ↓", "check.overlap_rate", "mean", "{:.3f}", "min"),
    ("N̄", "N", "mean", "{:.1f}", None),
    ("median s ↓", "seconds", "median", "{:.1f}", "min"),
)


def _aggregate(rows, key: str, how: str) -> float | None:
    values = [r.get(key) for r in rows]
    nums = finite(values)
    if any(isinstance(v, float) and v == float("inf") for v in values):
        return float("inf")  # e.g. CD of an abstraction with no primitives
    if not nums:
        return None
    return statistics.fmean(nums) if how == "mean" else statistics.median(nums)


def table(rows: Sequence[dict], pipelines: Sequence[str]) -> list[str]:
    """Markdown lines of one Table-1 style table over ``rows``."""
    head = ["Pipeline", *[c[0] for c in COLUMNS], "meshes"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" + ":---:|" * len(COLUMNS) + "---:|"]
    cells: dict[str, list[str]] = {}
    shown: dict[str, list[float | None]] = {}
    for p in pipelines:
        mine = [r for r in rows if r.get("pipeline") == p]
        ok = [r for r in mine if r.get("status") == "ok"]
        text, values = [], []
        for _, key, how, fmt, _ in COLUMNS:
            v = _aggregate(ok, key, how)
            text.append("–" if v is None else fmt.format(v))
            values.append(None if v is None else float(fmt.format(v)))  # rank what is shown
        cells[p] = text + [f"{len(ok)}/{len(mine)}"]
        shown[p] = values
    for j, (_, _, _, _, better) in enumerate(COLUMNS):
        ranked = [shown[p][j] for p in pipelines if shown[p][j] is not None]
        if better is None or len(ranked) < 2:
            continue
        best = min(ranked) if better == "min" else max(ranked)
        for p in pipelines:
            if shown[p][j] == best:
                cells[p][j] = f"**{cells[p][j]}**"
    lines += ["| " + " | ".join([p, *cells[p]]) + " |" for p in pipelines]
    return lines


def _duration(seconds: float) -> str:
    s = int(round(seconds))
    return f"{s // 3600} h {s % 3600 // 60:02d} min {s % 60:02d} s" if s >= 3600 else (
        f"{s // 60} min {s % 60:02d} s" if s >= 60 else f"{seconds:.1f} s")


def _subset(name: str) -> str | None:
    return name.split("/", 1)[0] if "/" in name else None


def render(rows: Sequence[dict], pipelines: Sequence[str], wall_s: float | None = None,
           workers: str | None = None) -> str:
    """The whole ``summary.md``.

    Parameters
    ----------
    rows : sequence of dict
        ``results.csv`` rows.
    pipelines : sequence of str
        In column order.
    wall_s : float, optional
        The sweep's wall time (for meshes per hour).
    workers : str, optional
        How the jobs ran (e.g. "joblib, 2 workers").
    """
    meshes = sorted({r["mesh"] for r in rows})
    ok = [r for r in rows if r.get("status") == "ok"]
    failed = [r for r in rows if r.get("status") != "ok"]
    out = ["# Benchmark summary", "",
           f"{len(meshes)} mesh{'' if len(meshes) == 1 else 'es'} × {len(pipelines)} "
           f"pipeline{'' if len(pipelines) == 1 else 's'} ({', '.join(pipelines)}) = "
           f"{len(rows)} jobs: {len(ok)} ok, {len(failed)} failed."]
    if wall_s is not None:
        rate = len(meshes) / (wall_s / 3600.0) if wall_s > 0 else float("nan")
        out[-1] += (f" Wall time {_duration(wall_s)}, {rate:.1f} meshes per hour"
                    + (f" ({workers})." if workers else "."))
    full = [r for r in ok if r.get("n_stages") and r.get("cached_stages") == r.get("n_stages")]
    part = [r for r in ok if r.get("cached_stages") and r not in full]
    if full or part:
        out += ["", f"Stage cache: {len(full)} of {len(ok)} finished jobs were served entirely "
                f"from the cache, {len(part)} partly; their seconds leave out the stages served "
                "from the cache (e.g. a mesh's voxelize, computed by the first pipeline that ran "
                "on it)."]
    out += ["", *table(rows, pipelines), "",
            "Means over the meshes each pipeline finished (the `meshes` column); best value in "
            "bold, except N̄, which the paper's Table 1 does not rank. `median s`: the median "
            "over meshes of each job's wall time (mesh loading and every stage, from "
            "`metrics.json`). Per-mesh values: `results.csv`."]
    subsets = sorted({s for s in map(_subset, meshes) if s})
    if len(subsets) > 1:
        for s in subsets:
            mine = [r for r in rows if _subset(r["mesh"]) == s]
            n = len({r["mesh"] for r in mine})
            out += ["", f"## {s}/ ({n} meshes)", "", *table(mine, pipelines)]
    if failed:
        out += ["", "## Failed jobs", "", *markdown_table(
            ["mesh", "pipeline", "reason"],
            [[r["mesh"], r["pipeline"], r.get("reason")] for r in failed])]
    return "\n".join(out) + "\n"


def markdown_table(head: Sequence[str], rows: Sequence[Sequence]) -> list[str]:
    """Markdown lines of a plain table: ``head``, then one line per row, every cell as
    ``str`` gives it (``None``: empty) with ``|`` escaped and line breaks flattened."""
    lines = ["| " + " | ".join(map(_cell, head)) + " |", "|" + "---|" * len(head)]
    return lines + ["| " + " | ".join(map(_cell, row)) + " |" for row in rows]


def _cell(text) -> str:
    return str("" if text is None else text).replace("|", "\\|").replace("\n", " ")
