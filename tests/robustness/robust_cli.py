"""What the robustness tests share: a tiny box mesh, a CLI runner and the checks every
hostile case makes (one stderr line, no traceback, nothing changed)."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np

LIGHTSQ = Path(sys.executable).with_name("lightsq")
#: The cheapest end-to-end run: the carving pipeline on a 24³ grid, no preview image.
CHEAP = ["pipeline=carve", "++preview=false", "stage.voxelize.resolution=24"]

BOX_VERTICES = np.array([[x, y, z] for x in (0.0, 1.0) for y in (0.0, 2.0) for z in (0.0, 3.0)])
BOX_FACES = np.array([[0, 2, 3], [0, 3, 1], [4, 5, 7], [4, 7, 6], [0, 1, 5], [0, 5, 4],
                      [2, 6, 7], [2, 7, 3], [0, 4, 6], [0, 6, 2], [1, 3, 7], [1, 7, 5]])


def write_obj(path: Path, vertices=BOX_VERTICES, faces=BOX_FACES) -> Path:
    """An OBJ of ``vertices`` and 0-based ``faces``, coordinates written exactly (``%r``)."""
    lines = [f"v {x!r} {y!r} {z!r}" for x, y, z in np.asarray(vertices, dtype=float).tolist()]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in np.asarray(faces)]
    path.write_text("\n".join(lines) + "\n")
    return path


def lightsq(args, cwd, timeout=180, **popen):
    """Run the ``lightsq`` command; ``popen`` goes to :class:`subprocess.Popen` when given."""
    cmd = [str(LIGHTSQ), *map(str, args)]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "HYDRA_FULL_ERROR": "0"}
    if popen:
        return subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True, **popen)
    return subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)


def refused_in_process(args, cwd, monkeypatch, capsys):
    """``lightsq ARGS`` run by :func:`lightsq.cli.main` in this process, for the refusals
    decided before Hydra starts (settings, the run folder); ``(exit code, stdout, stderr)``.
    The same checks through a real process are made once per kind by the tests that use
    :func:`lightsq`; this keeps the many spellings from paying a process start each."""
    from hydra.core.hydra_config import HydraConfig

    from lightsq import cli

    monkeypatch.chdir(cwd)
    monkeypatch.setattr(sys, "argv", ["lightsq", *map(str, args)])
    try:
        cli.main()
    except SystemExit as stop:
        code = stop.code
    else:
        raise AssertionError("the command was not refused")
    finally:
        HydraConfig.instance().cfg = None  # the composed config main() left set
    out = capsys.readouterr()
    return code, out.out, out.err


def assert_one_error_line(stderr: str, stdout: str = "", *words: str, prefix="lightsq: error: "):
    """Exactly one stderr line, the error prefix, every word in it, no traceback anywhere."""
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert lines[0].startswith(prefix), lines[0]
    for word in words:
        assert word in lines[0], (word, lines[0])
    assert "Traceback" not in stderr + stdout


def snapshot(root: Path) -> dict[str, bytes | None]:
    """Every entry under ``root`` (relative path -> bytes, ``None`` for folders)."""
    return {str(p.relative_to(root)): (None if p.is_dir() else p.read_bytes())
            for p in sorted(root.rglob("*"))}
