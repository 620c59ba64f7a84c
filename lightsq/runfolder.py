"""The CLI's run folder: claimed on the resolved config, filled aside, published by a rename.

A run never writes into a folder it did not create, and never removes one:

1. :func:`check` looks at the run folder the *resolved* configuration names (after
   quoting, ``++``, repeated keys and interpolations such as ``${oc.env:X}``): it must not
   exist, or be an empty folder; a live run staging into it refuses a second one.
2. :func:`stage` creates a fresh scratch folder beside it (``.<name>.run-<pid>-…``, see
   :mod:`lightsq.pipeline.scratch`), removing first those of runs that were killed.
   Hydra is pointed at that folder, so its ``.hydra/`` records and ``lightsq.log`` land
   there along with the run's files, never in the run folder itself.
3. :func:`publish` renames the scratch folder onto the run folder. ``rename(2)`` replaces
   a missing or empty folder and fails on a non-empty one, so of two runs started at
   once into the same folder exactly one publishes; the other's files are discarded.

A failed or killed run therefore leaves the run folder as it found it (absent, or empty),
and the same command can be run again at once.
"""

from __future__ import annotations

import errno
import os
import re
import shutil
from pathlib import Path

from omegaconf import OmegaConf

from .errors import OutputError
from .pipeline import scratch

_HINT = "choose another hydra.run.dir; nothing was written"


def _prefix(target: Path) -> str:
    return f".{target.name}.run-"


def check(target: Path) -> None:
    """Refuse a run folder that exists (other than empty) or that a live run is staging.

    Raises
    ------
    OutputError
        ``target`` is not a folder, is a non-empty folder, cannot be read, or another
        run is staging into it.
    """
    try:
        if target.is_symlink() or (target.exists() and not target.is_dir()):
            raise OutputError(target, f"run folder exists and is not a folder ({_HINT})")
        if target.is_dir() and any(target.iterdir()):
            raise OutputError(target, f"run folder already exists and is not empty ({_HINT})")
    except OSError as err:
        raise OutputError(target, f"cannot use this run folder: {err.strerror or err}") from None
    pids = scratch.live_writers(target.parent, _prefix(target))
    if pids:
        raise OutputError(target, f"another lightsq run (pid {pids[0]}) is writing this run "
                                  f"folder ({_HINT})")


def stage(target: Path) -> Path:
    """Create the scratch folder a run into ``target`` fills (its parents too, as needed).

    Raises
    ------
    OutputError
        The folder cannot be created (read-only or missing parent, a file in the way, ...).
    """
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        scratch.sweep(target.parent, _prefix(target))
        return scratch.create(target.parent, _prefix(target))
    except OSError as err:
        raise OutputError(target, f"cannot create the run folder: {err.strerror or err}") from None


def target_of(folder: Path) -> Path | None:
    """The run folder that scratch folder ``folder`` (made by :func:`stage`) will become."""
    m = re.fullmatch(r"\.(.+)\.run-\d+-[0-9a-f]{8}-[0-9a-f]{8}", folder.name)
    return folder.with_name(m.group(1)) if m else None


def publish(folder: Path, target: Path) -> None:
    """Rename the filled scratch ``folder`` onto ``target``; record ``target`` in Hydra's files.

    Raises
    ------
    OutputError
        ``target`` was filled meanwhile (another run published first) or the rename
        failed; ``folder`` is left for the caller to discard.
    """
    _record_run_dir(folder, target)
    try:
        os.rename(folder, target)
    except OSError as err:
        if err.errno in (errno.ENOTEMPTY, errno.EEXIST, errno.ENOTDIR, errno.EISDIR):
            raise OutputError(target, "another run wrote this run folder meanwhile; this "
                                      "run's files were discarded") from None
        raise OutputError(target, f"cannot move the run's files into place: "
                                  f"{err.strerror or err}") from None


def discard(folder: Path) -> None:
    """Remove a scratch folder made by :func:`stage` (and nothing else)."""
    if target_of(folder) is not None:
        shutil.rmtree(folder, ignore_errors=True)


def _record_run_dir(folder: Path, target: Path) -> None:
    """Name ``target``, not the scratch folder, as the run dir in ``.hydra/hydra.yaml``
    (and drop the override that pointed Hydra at the scratch folder)."""
    path = folder / ".hydra" / "hydra.yaml"
    if not path.is_file():  # hydra.output_subdir=null: Hydra kept no records
        return
    cfg = OmegaConf.load(path)
    for key in ("hydra.run.dir", "hydra.runtime.output_dir"):
        if OmegaConf.select(cfg, key) is not None:
            OmegaConf.update(cfg, key, str(target), merge=False)
    overrides = OmegaConf.select(cfg, "hydra.overrides.hydra")
    if overrides is not None:
        OmegaConf.update(cfg, "hydra.overrides.hydra",
                         [o for o in overrides if folder.name not in o], merge=False)
    OmegaConf.save(cfg, path)
