"""``plots/``: the benchmark's figures (matplotlib, no display needed).

* ``box_<metric>.png``: one box per pipeline for each of CD, EMD, Voxel-IoU, OR and N;
* ``seconds_per_stage.png``: each pipeline's mean seconds per stage, stacked;
* ``n_vs_iou.png``: N against Voxel-IoU, one point per (mesh, pipeline);
* ``budget_iou.png`` (when budgets were swept): each pipeline's mean Voxel-IoU against its
  mean N, one point per budget (``<pipeline>@K``, and the pipeline without one).
"""

from __future__ import annotations

import statistics
from collections.abc import Sequence
from pathlib import Path

from lightsq.bench.results import finite

BOXES = (("cd", "CD ↓"), ("emd", "EMD ↓"), ("iou", "Voxel-IoU ↑"), ("overlap_rate", "OR ↓"),
         ("N", "N (primitives)"))


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")  # files only; never needs a display
    import matplotlib.pyplot as plt

    return plt


def write_plots(folder: Path, rows: Sequence[dict], pipelines: Sequence[str]) -> list[Path]:
    """Write every figure into ``folder``; returns the files written."""
    plt = _pyplot()
    folder.mkdir(parents=True, exist_ok=True)
    ok = [r for r in rows if r.get("status") == "ok"]
    by_pipe = {p: [r for r in ok if r.get("pipeline") == p] for p in pipelines}
    written = []
    for key, title in BOXES:
        fig, ax = plt.subplots(figsize=(1.6 + 1.3 * len(pipelines), 3.6))
        data = [finite(r.get(key) for r in by_pipe[p]) for p in pipelines]
        ax.boxplot([d if d else [float("nan")] for d in data], tick_labels=list(pipelines))
        ax.set_title(title)
        ax.grid(axis="y", alpha=0.3)
        written.append(_save(fig, folder / f"box_{key}.png", plt))

    stages = list(dict.fromkeys(k for r in ok for k in r if k.startswith("seconds.")))
    fig, ax = plt.subplots(figsize=(1.6 + 1.3 * len(pipelines), 3.8))
    bottom = [0.0] * len(pipelines)
    for stage in stages:
        means = [statistics.fmean(finite(r.get(stage) for r in by_pipe[p]) or [0.0]) for p in pipelines]
        ax.bar(list(pipelines), means, bottom=bottom, label=stage.split(".", 1)[1])
        bottom = [b + m for b, m in zip(bottom, means)]
    ax.set_ylabel("mean seconds per mesh")
    ax.set_title("seconds per stage")
    if stages:
        ax.legend(fontsize="small")
    written.append(_save(fig, folder / "seconds_per_stage.png", plt))

    fig, ax = plt.subplots(figsize=(5.0, 3.8))
    for p in pipelines:
        pts = [(r["N"], r["iou"]) for r in by_pipe[p]
               if finite([r.get("N")]) and finite([r.get("iou")])]
        if pts:
            ax.scatter(*zip(*pts), label=p, alpha=0.75, s=18)
    ax.set_xlabel("N (primitives)")
    ax.set_ylabel("Voxel-IoU")
    ax.set_title("N vs IoU")
    ax.grid(alpha=0.3)
    if ok:
        ax.legend(fontsize="small")
    written.append(_save(fig, folder / "n_vs_iou.png", plt))
    curves = budget_curves(by_pipe)
    if curves:
        fig, ax = plt.subplots(figsize=(5.0, 3.8))
        for base, pts in curves.items():
            ax.plot([n for _, n, _ in pts], [iou for _, _, iou in pts], marker="o", label=base)
            for k, n, iou in pts:
                ax.annotate("none" if k is None else str(k), (n, iou), fontsize="x-small",
                            textcoords="offset points", xytext=(4, -8))
        ax.set_xlabel("mean N (primitives)")
        ax.set_ylabel("mean Voxel-IoU")
        ax.set_title("IoU against the primitive budget")
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small")
        written.append(_save(fig, folder / "budget_iou.png", plt))
    return written


def budget_curves(by_pipe: dict) -> dict:
    """``{pipeline: [(K or None, mean N, mean IoU), ...]}`` by increasing mean N, for the
    pipelines run with at least one budget (labels ``<pipeline>@K``); a label whose rows
    have no finite N or IoU is left out."""
    groups: dict = {}
    for label, rows in by_pipe.items():
        base, _, k = label.partition("@")
        n, iou = finite(r.get("N") for r in rows), finite(r.get("iou") for r in rows)
        if n and iou:
            groups.setdefault(base, []).append((int(k) if k else None, statistics.fmean(n),
                                                statistics.fmean(iou)))
    return {b: sorted(pts, key=lambda p: p[1]) for b, pts in groups.items()
            if any(k is not None for k, _, _ in pts)}


def _save(fig, path: Path, plt) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
