"""Progress of long loops, reported to whoever listens, and its terminal display.

Geometry code calls :func:`report` in its long loops (voxelize's distance queries, the
convex split's cuts, the fill's primitives). It knows nothing of stages or terminals: a
listener set for the current context (:func:`listening`) receives ``(task, done,
total)``, and with none set a report costs one context-variable lookup. A context
variable rather than a global, so that concurrent jobs in one process (threads of the
viewer's refine, the tests) each report to their own listener or to none; threads a loop
starts itself inherit nothing, so reports belong in the loop's own thread.

:class:`TerminalProgress` is the CLI's listener: one line per stage as it starts and
ends (the pipeline runner's ``on_start`` / ``on_event``), rewritten in place with the
stage's inner counter.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar

import numpy as np

Listener = Callable[[str, int, int], None]

_listener: ContextVar[Listener | None] = ContextVar("lightsq_progress", default=None)


def report(task: str, done: int, total: int) -> None:
    """Tell the current listener, if any, that ``done`` of ``total`` units of ``task`` are done."""
    listener = _listener.get()
    if listener is not None:
        listener(task, done, total)


@contextmanager
def listening(listener: Listener | None) -> Iterator[None]:
    """Send this context's :func:`report` calls to ``listener`` (``None``: to nobody)."""
    token = _listener.set(listener)
    try:
        yield
    finally:
        _listener.reset(token)


def chunked(fn: Callable[[np.ndarray], np.ndarray], points: np.ndarray, task: str,
            size: int = 1 << 16) -> np.ndarray:
    """``fn(points)`` computed by blocks of ``size`` rows, reporting ``task`` after each.

    ``fn`` must treat rows independently (``fn(a ++ b) == fn(a) ++ fn(b)``), as point
    queries do; blocks of 65,536 keep the per-call overhead well under 1 %.
    """
    n = len(points)
    out = []
    for start in range(0, n, size):
        out.append(fn(points[start:start + size]))
        report(task, min(start + size, n), n)
    return np.concatenate(out) if out else fn(points)


class TerminalProgress:
    """Stage lines with an in-place counter on a terminal stream (stderr).

    ``[3/12] convex_split: cuts 4/32`` while a stage runs, then ``[3/12] convex_split
    6.31 s`` (or ``cached``) on a line of its own. Counter updates are drawn at most every
    ``interval_s`` seconds, so a tight loop's reports cost no terminal writes.
    """

    def __init__(self, stream, interval_s: float = 0.1):
        self.stream = stream
        self.interval_s = float(interval_s)
        self._stage = ""
        self._drawn = 0.0

    def _write(self, text: str, end: str = "") -> None:
        self.stream.write("\r\x1b[K" + text + end)  # carriage return, clear the line
        self.stream.flush()

    def stage_started(self, name: str, index: int, total: int) -> None:
        self._stage = f"[{index}/{total}] {name}"
        self._drawn = time.monotonic()
        self._write(self._stage + " ...")

    def stage_finished(self, record) -> None:
        how = "cached" if record.cached else f"{record.seconds:.2f} s"
        self._write(f"{self._stage} {how}", end="\n")

    def __call__(self, task: str, done: int, total: int) -> None:
        now = time.monotonic()
        if now - self._drawn < self.interval_s and done < total:
            return
        self._drawn = now
        self._write(f"{self._stage}: {task} {done}/{total}")


def terminal_progress(stream, quiet: bool = False) -> TerminalProgress | None:
    """A :class:`TerminalProgress` on ``stream``, or ``None`` when ``quiet`` or when the
    stream is not a terminal (a log file, a pipe, a benchmark job's ``run.log``)."""
    isatty = getattr(stream, "isatty", None)
    if quiet or isatty is None or not isatty():
        return None
    return TerminalProgress(stream)
