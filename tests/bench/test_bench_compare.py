"""lightsq.bench.compare: each mesh through two source trees, side by side."""

import re
from pathlib import Path

import pytest

from lightsq.app import SAMPLE_MESH
from lightsq.bench import compare

REPO = Path(__file__).resolve().parents[2]


def test_each_mesh_runs_in_both_trees_with_its_seconds_iou_and_memory(capsys):
    rc = compare.main([str(SAMPLE_MESH), "--baseline", str(REPO), "--pipeline", "carve",
                       "--override", "stage.voxelize.resolution=20"])
    assert rc == 0
    out = capsys.readouterr().out
    row = next(line for line in out.splitlines() if line.startswith(f"| {SAMPLE_MESH.name} |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    base_s, this_s, ratio = (float(c) for c in cells[1:4])
    # the cells are rounded to 0.01: the ratio of the printed seconds is that close
    rounding = 0.005 + (this_s / base_s) * (0.005 / this_s + 0.005 / base_s) + 1e-9
    assert base_s > 0 and this_s > 0 and ratio == pytest.approx(this_s / base_s, abs=rounding)
    iou_b, iou_n = cells[4].split(" → ")
    assert iou_b == iou_n and 0.3 < float(iou_n) <= 1.0      # the same tree both times
    mb_b, mb_n = (float(v) for v in cells[6].split(" → "))
    assert 50 < mb_b < 4000 and 50 < mb_n < 4000
    assert re.search(r"median seconds [\d.]+ → [\d.]+ \(ratio of medians", out)


def test_a_baseline_that_is_no_source_tree_is_refused(tmp_path):
    with pytest.raises(SystemExit) as err:
        compare.main([str(SAMPLE_MESH), "--baseline", str(tmp_path)])
    assert err.value.code == 1
