"""Progress: reports reach the context's listener only; the terminal display's lines."""

import functools
import io
import re
import sys
import threading

import numpy as np

from lightsq import app, progress
from lightsq.geometry.grid import Grid
from lightsq.geometry.mcts import convex_split
from lightsq.geometry.slices import saliency_planes
from lightsq.api import load_config
from lightsq.pipeline.runner import NodeRecord


class Tty(io.StringIO):
    def isatty(self):
        return True


def test_reports_reach_the_listener_of_their_context_only():
    heard = []
    progress.report("lost", 1, 2)  # nobody listens: nothing happens
    with progress.listening(lambda *a: heard.append(a)):
        progress.report("a", 1, 2)
        with progress.listening(None):
            progress.report("muted", 1, 1)
        other = threading.Thread(target=progress.report, args=("thread", 1, 1))
        other.start()
        other.join()
        progress.report("a", 2, 2)
    progress.report("after", 1, 1)
    assert heard == [("a", 1, 2), ("a", 2, 2)]


def test_chunked_gives_the_whole_answer_and_counts_up_to_it():
    points = np.arange(30.0).reshape(10, 3)
    heard = []
    with progress.listening(lambda *a: heard.append(a)):
        out = progress.chunked(lambda p: p.sum(axis=1), points, "sums", size=4)
    np.testing.assert_array_equal(out, points.sum(axis=1))
    assert heard == [("sums", 4, 10), ("sums", 8, 10), ("sums", 10, 10)]


def test_terminal_lines_and_a_throttled_counter():
    tty = Tty()
    display = progress.TerminalProgress(tty, interval_s=3600.0)
    display.stage_started("fill", 2, 5)
    for done in range(1, 100):
        display("primitives", done, 100)   # inside the interval: not drawn ...
    display("primitives", 100, 100)        # ... except the last
    display.stage_finished(NodeRecord("fill", "Fill", "k", False, 1.234))
    display.stage_started("export", 3, 5)
    display.stage_finished(NodeRecord("export", "Export", "k", True, 0.01))
    shown = [part for part in tty.getvalue().split("\r\x1b[K") if part]
    assert shown == ["[2/5] fill ...", "[2/5] fill: primitives 100/100", "[2/5] fill 1.23 s\n",
                     "[3/5] export ...", "[3/5] export cached\n"]


def test_no_display_off_a_terminal_or_when_quiet():
    assert progress.terminal_progress(io.StringIO()) is None
    assert progress.terminal_progress(Tty(), quiet=True) is None
    assert isinstance(progress.terminal_progress(Tty()), progress.TerminalProgress)


def test_a_job_on_a_terminal_shows_every_stage_and_the_inner_counters(monkeypatch):
    # Every report drawn: a fill faster than the display's 10 Hz would show no counter.
    monkeypatch.setattr(progress.TerminalProgress, "__init__", functools.partialmethod(
        progress.TerminalProgress.__init__, interval_s=0.0))
    tty = Tty()
    monkeypatch.setattr(sys, "stderr", tty)
    cfg = load_config("carve", ["cache.enabled=false", "stage.voxelize.resolution=24"])
    app.run_job(cfg, None)
    text = tty.getvalue()
    stages = [str(node.name) for node in cfg.pipeline.nodes]
    n = len(stages)
    for i, stage in enumerate(stages, start=1):
        assert f"[{i}/{n}] {stage} ..." in text
        assert re.search(rf"\[{i}/{n}\] {stage} \d+\.\d\d s\n", text), stage
    # The band's exact distances: every voxel near the surface, not the whole 24^3 grid.
    v, f = stages.index("voxelize") + 1, stages.index("fill") + 1
    done = re.findall(rf"\[{v}/{n}\] voxelize: distance queries (\d+)/(\d+)", text)
    assert done and done[-1][0] == done[-1][1] and 0 < int(done[-1][1]) < 24 ** 3
    assert f"[{f}/{n}] fill: primitives " in text
    quiet = Tty()
    monkeypatch.setattr(sys, "stderr", quiet)
    app.run_job(load_config("carve", ["cache.enabled=false", "stage.voxelize.resolution=24",
                                      "quiet=true"]), None)
    # Only no progress: a logging handler an earlier test left may still write here.
    assert "[1/5]" not in quiet.getvalue() and "distance queries" not in quiet.getvalue()


def test_the_convex_split_counts_its_parts():
    g = Grid(32)
    shape = np.zeros(g.shape, bool)
    shape[4:26, 10:20, 4:10] = True          # an L: a foot ...
    shape[4:10, 10:20, 4:26] = True          # ... and an upright
    heard = []
    with progress.listening(lambda *a: heard.append(a)):
        labels = convex_split(shape, g, saliency_planes(np.where(shape, -1.0, 1.0), g))
    assert heard[0] == ("parts", 1, 32)
    assert heard[-1] == ("parts", labels.max() + 1, 32) and labels.max() + 1 >= 2
