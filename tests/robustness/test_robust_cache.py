"""Interrupted cache writes: the temporary folders of killed writers are swept, never
those of live writers or of another machine's."""

import subprocess
import sys

from lightsq.pipeline import Cache, scratch

KEY = "a" * 64


def _killed_writers_folder(parent):
    """A scratch folder left by a process that has ended without renaming it."""
    code = ("import sys; from pathlib import Path; from lightsq.pipeline import scratch; "
            "print(scratch.create(Path(sys.argv[1]), '.tmp-'))")
    out = subprocess.run([sys.executable, "-c", code, str(parent)], check=True,
                         capture_output=True, text=True).stdout.strip()
    (parent / out).joinpath("artifacts.npz").write_bytes(b"half")
    return parent / out


def test_put_sweeps_temporaries_of_killed_writers_only(tmp_path):
    node = tmp_path / "fill"
    node.mkdir()
    dead = _killed_writers_folder(node)
    live = scratch.create(node, ".tmp-")
    foreign = node / f".tmp-{scratch.writer(dead, '.tmp-')}-00000000-12345678"
    foreign.mkdir()
    Cache(tmp_path).put("fill", KEY, {"y": 1}, {})
    assert not dead.exists()
    assert live.is_dir() and foreign.is_dir()
    assert Cache(tmp_path).get("fill", KEY) == {"y": 1}
    assert sorted(p.name for p in node.iterdir()) == sorted([KEY, live.name, foreign.name])


def test_writer_reads_only_this_machines_names():
    assert scratch.writer("/x/.tmp-12-abc", ".tmp-") is None
    assert scratch.writer("/x/.other-12-00000000-abcdef01", ".tmp-") is None
