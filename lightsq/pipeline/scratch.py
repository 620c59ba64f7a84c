"""Scratch folders named after their writer, so leftovers of a killed writer can be told apart.

A writer that fills a folder and then renames it into place (a cache entry, a run folder)
creates it as ``<prefix><pid>-<host>-<token>`` beside the destination: ``pid`` is the
writer's process id, ``host`` a short hash of its machine's name and ``token`` a random
suffix. A process killed before its rename (kill -9, a power cut) leaves that folder
behind; :func:`sweep` removes the ones whose writer is gone. Only folders of this machine
whose process id no longer exists are judged gone: a writer on another machine sharing
the folder, a live writer of this machine, and a recycled process id all keep theirs
(the last only until that process ends), so a sweep never deletes work in progress.
"""

from __future__ import annotations

import hashlib
import os
import re
import secrets
import shutil
import socket
from pathlib import Path

_HOST = hashlib.sha256(socket.gethostname().encode("utf-8", "replace")).hexdigest()[:8]
_SUFFIX = re.compile(r"(\d+)-([0-9a-f]{8})-[0-9a-f]{8}")


def create(parent: Path, prefix: str) -> Path:
    """Create and return a new, empty scratch folder ``parent/<prefix><pid>-<host>-<token>``.

    Raises ``OSError`` when ``parent`` does not exist or cannot be written.
    """
    path = Path(parent) / f"{prefix}{os.getpid()}-{_HOST}-{secrets.token_hex(4)}"
    path.mkdir()
    return path


def writer(path: Path, prefix: str) -> int | None:
    """The process id that wrote scratch folder ``path`` on this machine, else ``None``.

    ``None`` also for names that are not ``prefix`` followed by a scratch suffix, and for
    folders written on another machine.
    """
    name = Path(path).name
    if not name.startswith(prefix):
        return None
    m = _SUFFIX.fullmatch(name[len(prefix):])
    return int(m.group(1)) if m and m.group(2) == _HOST else None


def alive(pid: int) -> bool:
    """Whether a process with id ``pid`` exists on this machine."""
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by another user
        return True
    return True


def live_writers(parent: Path, prefix: str) -> list[int]:
    """Process ids of the live writers of scratch folders ``prefix*`` in ``parent``."""
    pids = (writer(p, prefix) for p in _candidates(parent, prefix))
    return sorted(pid for pid in pids if pid is not None and alive(pid))


def sweep(parent: Path, prefix: str) -> list[Path]:
    """Remove the scratch folders ``prefix*`` in ``parent`` whose writer is gone.

    Returns the folders removed. A folder is first renamed to a name no writer uses, so
    two sweeps never both delete, and a half-deleted folder never looks like a live one.
    """
    removed = []
    for path in _candidates(parent, prefix):
        pid = writer(path, prefix)
        if pid is None or alive(pid):
            continue
        trash = path.with_name(f".trash-{secrets.token_hex(8)}")
        try:
            os.rename(path, trash)
        except OSError:  # another sweep took it first
            continue
        shutil.rmtree(trash, ignore_errors=True)
        removed.append(path)
    return removed


def _candidates(parent: Path, prefix: str) -> list[Path]:
    try:
        entries = list(os.scandir(parent))
    except OSError:  # no such folder yet, or unreadable: nothing of ours there
        return []
    return [Path(e.path) for e in entries
            if e.name.startswith(prefix) and e.is_dir(follow_symlinks=False)]
