"""The progress line of a sweep: jobs done / total, failures, running time.

It watches the run folders rather than the launcher, so it works the same with every
launcher whose jobs write to a file system this process sees (joblib, a local or
shared-disk Ray cluster, Submitit): a job is done when its ``row.json`` is newer than the
sweep's start. On a terminal the line is rewritten in place; otherwise a line is printed
each time the count changes.
"""

from __future__ import annotations

import json
import sys
import threading
import time
from pathlib import Path


def _clock(seconds: float) -> str:
    s = int(seconds)
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"


class Progress:
    """A daemon thread that reports ``done/total`` for the row files under ``out_dir``."""

    def __init__(self, out_dir: Path, total: int, started: float, interval_s: float = 1.0, stream=None):
        self.out_dir = Path(out_dir)
        self.total = int(total)
        self.started = float(started)
        self.interval_s = float(interval_s)
        self.stream = stream or sys.stderr
        self._seen: dict[Path, str] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="lightsq-bench-progress", daemon=True)
        self._last = None
        self._tty = bool(getattr(self.stream, "isatty", lambda: False)())

    def counts(self) -> tuple[int, int]:
        """``(done, failed)`` so far."""
        for f in self.out_dir.glob("runs/*/*/row.json"):
            if f in self._seen:
                continue
            try:
                if f.stat().st_mtime + 1.0 < self.started:
                    continue  # left by an earlier sweep
                row = json.loads(f.read_text())
            except (OSError, ValueError):
                continue  # being replaced right now; next time
            if (row.get("finished_at") or 0) >= self.started:
                self._seen[f] = row.get("status", "failed")
        failed = sum(1 for s in self._seen.values() if s != "ok")
        return len(self._seen), failed

    def line(self) -> str:
        done, failed = self.counts()
        extra = f", {failed} failed" if failed else ""
        return f"lightsq-bench: {done}/{self.total} jobs done{extra}, {_clock(time.time() - self.started)} elapsed"

    def _show(self, final: bool = False) -> None:
        text = self.line()
        key = text.rsplit(",", 1)[0]  # the counts, without the clock
        if self._tty:
            self.stream.write("\r" + text + ("\n" if final else ""))
        elif key != self._last:
            self.stream.write(text + "\n")
        self.stream.flush()
        self._last = key

    def _loop(self) -> None:
        while not self._stop.wait(self.interval_s):
            self._show()

    def start(self) -> "Progress":
        self._show()
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=5)
        self._show(final=True)
