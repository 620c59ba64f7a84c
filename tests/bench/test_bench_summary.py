"""summary.md: Table 1's layout, the best value of each column bold, N never."""

from lightsq.bench.summary import render, table


def _row(p, mesh, cd, emd, iou, orate, n, sec, status="ok"):
    return {"mesh": mesh, "pipeline": p, "status": status, "cd": cd, "emd": emd, "iou": iou,
            "overlap_rate": orate, "N": n, "seconds": sec}


ROWS = [
    _row("a", "m1", 0.0400, 0.050, 0.90, 1.010, 10, 5.0), _row("a", "m2", 0.0600, 0.070, 0.80, 1.030, 20, 7.0),
    _row("b", "m1", 0.0300, 0.060, 0.95, 1.500, 60, 9.0), _row("b", "m2", 0.0300, 0.060, 0.93, 1.700, 70, 11.0),
    _row("c", "m1", None, None, None, None, None, None, status="failed"),
    _row("c", "m2", 0.0300, 0.061, 0.70, 1.020, 5, 6.0),
]


def _cells(lines, p):
    for line in lines:
        cells = [c.strip() for c in line.strip("|").split("|")]
        if cells[0] == p:
            return cells[1:]
    raise AssertionError(p)


def test_best_values_are_bold_ties_included_and_n_is_not_ranked():
    lines = table(ROWS, ["a", "b", "c"])
    assert lines[0] == "| Pipeline | CD ↓ | EMD ↓ | Voxel-IoU ↑ | OR ↓ | IoU check ↑ | OR check ↓ | N̄ | median s ↓ | meshes |"
    # Means over each pipeline's finished meshes (c's failed m1 is left out).
    assert _cells(lines, "a") == ["0.0500", "**0.0600**", "0.850", "**1.020**", "–", "–", "15.0", "**6.0**", "2/2"]
    assert _cells(lines, "b") == ["**0.0300**", "**0.0600**", "**0.940**", "1.600", "–", "–", "65.0", "10.0", "2/2"]
    assert _cells(lines, "c") == ["**0.0300**", "0.0610", "0.700", "**1.020**", "–", "–", "5.0", "**6.0**", "1/2"]


def test_a_single_pipeline_is_not_bolded():
    lines = table([r for r in ROWS if r["pipeline"] == "a"], ["a"])
    assert "**" not in "\n".join(lines)


def test_render_has_counts_rate_subsets_and_failures():
    rows = [dict(r, mesh=f"set{i % 2}/{r['mesh']}") for i, r in enumerate(ROWS)]
    text = render(rows, ["a", "b", "c"], wall_s=3600.0, workers="joblib launcher, 2 workers")
    assert "Wall time 1 h 00 min 00 s" in text and "meshes per hour (joblib launcher, 2 workers)" in text
    assert "## set0/" in text and "## set1/" in text
    assert "## Failed jobs" in text


def test_budget_runs_make_one_curve_per_pipeline(tmp_path):
    from lightsq.bench.plots import budget_curves, write_plots

    rows = [_row(label, m, 0.05, 0.06, iou, 1.0, n, 1.0)
            for label, m, iou, n in [("lightsq@8", "m1", 0.70, 8), ("lightsq@8", "m2", 0.74, 7),
                                     ("lightsq@16", "m1", 0.80, 16), ("lightsq@16", "m2", 0.82, 15),
                                     ("lightsq", "m1", 0.85, 60), ("lightsq", "m2", 0.87, 70),
                                     ("mps", "m1", 0.90, 50), ("mps", "m2", 0.88, 52)]]
    labels = ["lightsq", "lightsq@8", "lightsq@16", "mps"]
    by = {p: [r for r in rows if r["pipeline"] == p] for p in labels}
    curves = budget_curves(by)
    # mps ran without a budget only: no curve; lightsq's points by increasing mean N.
    assert list(curves) == ["lightsq"]
    assert [k for k, _, _ in curves["lightsq"]] == [8, 16, None]
    assert [round(n, 1) for _, n, _ in curves["lightsq"]] == [7.5, 15.5, 65.0]
    assert [round(i, 2) for _, _, i in curves["lightsq"]] == [0.72, 0.81, 0.86]
    names = {p.name for p in write_plots(tmp_path, rows, labels)}
    assert "budget_iou.png" in names and (tmp_path / "budget_iou.png").stat().st_size > 0
    assert "budget_iou.png" not in {p.name for p in write_plots(tmp_path / "none", rows[4:], ["lightsq", "mps"])}


def test_the_check_grid_columns_show_their_means_best_bold():
    rows = [dict(r, **{"check.iou": r["iou"] - 0.01 * i, "check.overlap_rate": r["overlap_rate"]})
            for i, r in enumerate(ROWS) if r["status"] == "ok"]
    lines = table(rows, ["a", "b"])
    # a: IoU 0.90, 0.79 on the check grid -> 0.845; b: 0.93, 0.90 -> 0.915.
    assert _cells(lines, "a")[4:6] == ["0.845", "**1.020**"]
    assert _cells(lines, "b")[4:6] == ["**0.915**", "1.600"]
