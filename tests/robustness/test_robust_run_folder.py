"""The run folder under misuse: it is decided on the resolved config, claimed by one run
only, filled aside and published by a rename, and never removed by a failing run."""

import json
import os
import resource
import signal
import time

import pytest

from robust_cli import CHEAP, assert_one_error_line, lightsq, refused_in_process, snapshot

# Several tests use the session's warm run: one worker takes them all (pytest-xdist).
pytestmark = pytest.mark.xdist_group("run_folder")

RUN_FILES = {"primitives.json", "primitives.glb", "parts.glb", "primitives.usda",
             "metrics.json", "lightsq.log", ".hydra"}


def _user_folder(tmp_path):
    folder = tmp_path / "D"
    (folder / "sub").mkdir(parents=True)
    (folder / "notes.txt").write_text("mine\n")
    (folder / "sub" / "data.bin").write_bytes(os.urandom(64))
    return folder


def _leftovers(parent):
    return [p.name for p in parent.iterdir() if ".run-" in p.name or p.name.startswith(".trash-")]


def _refused(args, cwd, monkeypatch, capsys, real: bool):
    """Exit code, stdout and stderr of a refused ``lightsq ARGS``, through a real process
    when ``real``."""
    if real:
        res = lightsq(args, cwd)
        return res.returncode, res.stdout, res.stderr
    return refused_in_process(args, cwd, monkeypatch, capsys)


@pytest.mark.parametrize("spelling", [
    ["hydra.run.dir='{D}'"],
    ["++hydra.run.dir={D}"],
    ["hydra.run.dir=${{oc.env:LIGHTSQ_TEST_DIR}}"],
    ["hydra.run.dir={tmp}/other", "hydra.run.dir={D}"],
], ids=["quoted", "plusplus", "interpolated", "twice"])
def test_non_empty_run_folder_is_refused_however_it_is_spelled(tmp_path, spelling, monkeypatch,
                                                               capsys):
    folder = _user_folder(tmp_path)
    before = snapshot(folder)
    monkeypatch.setenv("LIGHTSQ_TEST_DIR", str(folder))
    args = [s.format(D=folder, tmp=tmp_path) for s in spelling]
    # A bad input used to delete D once the guard was passed: it must now never be read.
    code, out, err = _refused([*args, f"input={tmp_path / 'missing.obj'}", *CHEAP], tmp_path,
                              monkeypatch, capsys, real=spelling[0].endswith("'{D}'"))
    assert code == 1
    assert_one_error_line(err, out, str(folder), "not empty")
    assert snapshot(folder) == before
    assert not (tmp_path / "other").exists() and not _leftovers(tmp_path)


def test_failed_run_leaves_an_empty_run_folder_in_place(tmp_path, box):
    folder = tmp_path / "D"
    folder.mkdir()
    res = lightsq([f"hydra.run.dir={folder}", f"input={tmp_path / 'missing.obj'}", *CHEAP],
                  tmp_path)
    assert res.returncode == 1
    assert_one_error_line(res.stderr, res.stdout, "missing.obj", "not found")
    assert folder.is_dir() and not any(folder.iterdir())
    assert not _leftovers(tmp_path)


def test_run_into_an_empty_folder_publishes_there(warm):
    cwd, args = warm
    folder = cwd / "empty_before"
    folder.mkdir()
    res = lightsq([*args, f"hydra.run.dir={folder}"], cwd)
    assert res.returncode == 0, res.stderr
    assert {p.name for p in folder.iterdir()} == RUN_FILES
    hydra = (folder / ".hydra" / "hydra.yaml").read_text()
    assert f"output_dir: {folder}" in hydra and ".run-" not in hydra
    assert f"run folder: {folder}" in res.stdout


def test_two_runs_into_one_folder_one_fails_cleanly(warm):
    cwd, args = warm
    folder = cwd / "shared"
    procs = [lightsq([*args, f"hydra.run.dir={folder}"], cwd, **{"start_new_session": True})
             for _ in range(2)]
    results = [(p.wait(timeout=180), *p.communicate()) for p in procs]
    codes = sorted(code for code, _, _ in results)
    assert codes == [0, 1], results
    _, out, err = next(r for r in results if r[0] == 1)
    assert_one_error_line(err, out, str(folder))
    assert {p.name for p in folder.iterdir()} == RUN_FILES
    assert json.loads((folder / "metrics.json").read_text())["N"] >= 1
    assert not _leftovers(cwd)


@pytest.mark.parametrize("where", ["file", "proc"])
def test_unusable_run_folder_gives_one_line(tmp_path, box, where, monkeypatch, capsys):
    if where == "file":
        folder = tmp_path / "taken"
        folder.write_text("a file\n")
    else:
        folder = "/proc/lightsq-run"
    code, out, err = _refused([f"hydra.run.dir={folder}", f"input={box}", *CHEAP], tmp_path,
                              monkeypatch, capsys, real=where == "file")
    assert code == 1
    assert_one_error_line(err, out, str(folder))
    if where == "file":
        assert folder.read_text() == "a file\n"


def _small_files():
    # A full disk, as the run sees it: any file past 64 KiB fails (EFBIG; Python ignores
    # SIGXFSZ), which parts.glb (~190 KB) reaches after the smaller files were written.
    resource.setrlimit(resource.RLIMIT_FSIZE, (64 * 1024, 64 * 1024))


def test_full_disk_leaves_no_partial_run_folder(warm):
    cwd, args = warm
    folder = cwd / "full"
    res = lightsq([*args, f"hydra.run.dir={folder}"], cwd, preexec_fn=_small_files)
    out, err = res.communicate(timeout=180)
    assert res.returncode == 1, err
    assert_one_error_line(err, out, str(folder), "cannot write")
    assert not folder.exists() and not _leftovers(cwd)


def test_killed_run_leaves_the_command_runnable(tmp_path, box):
    cache = tmp_path / "cache"
    args = [f"input={box}", f"cache.dir={cache}", "pipeline=carve", "++preview=false",
            "stage.voxelize.resolution=32"]
    folder = tmp_path / "R"
    proc = lightsq([*args, f"hydra.run.dir={folder}"], tmp_path, start_new_session=True)
    deadline = time.monotonic() + 120
    # Kill it once the job has started (Hydra's log exists in its scratch folder).
    while time.monotonic() < deadline and not any(
            (p / "lightsq.log").exists() for p in tmp_path.glob(".R.run-*")):
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    proc.communicate()
    assert not folder.exists()
    res = lightsq([*args, f"hydra.run.dir={folder}"], tmp_path)
    assert res.returncode == 0, res.stderr
    again = lightsq([*args, f"hydra.run.dir={tmp_path / 'R2'}"], tmp_path)
    assert again.returncode == 0, again.stderr
    for name in ("primitives.json", "primitives.glb", "parts.glb", "primitives.usda"):
        assert (folder / name).read_bytes() == (tmp_path / "R2" / name).read_bytes(), name
    assert not _leftovers(tmp_path)
    assert not list(cache.rglob(".tmp-*"))


def test_python_api_refuses_a_non_empty_run_folder(tmp_path):
    from lightsq import abstract
    from lightsq.app import SAMPLE_MESH
    from lightsq.errors import OutputError

    keep = tmp_path / "mine"
    keep.mkdir()
    (keep / "notes.txt").write_text("mine")
    with pytest.raises(OutputError, match="not empty"):
        abstract(SAMPLE_MESH, run_dir=keep)
    assert [p.name for p in keep.iterdir()] == ["notes.txt"]
