"""Content-addressed, on-disk store of node outputs.

An entry lives at ``root/<node>/<key>/`` and holds

* ``artifacts.npz`` - every numpy array of the outputs (loaded with ``allow_pickle=False``),
* ``values.json``   - the :mod:`codec` structure of the outputs dict, referring to those arrays,
* ``meta.json``     - the recipe and bookkeeping (node, implementation, version, params,
  input keys, outputs with their artifact names and value hashes, created, seconds).

Entries are written into a hidden temporary sibling (``.tmp-...``) and renamed into place,
so a reader never sees a half-written entry; if two runs race, the first rename wins and
the other copy is discarded. The temporary name records its writer (see :mod:`scratch`):
a write to a node's entries first removes the temporaries of writers that were killed. An entry that cannot be read is logged, moved out of the way
and reported as a miss.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import logging
import os
import re
import secrets
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from . import codec, scratch

log = logging.getLogger("lightsq.pipeline")

FORMAT = 1
_SAFE = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.\-]*")


def canonical_json(obj: Any) -> str:
    """Deterministic JSON (sorted keys, no spaces) used for hashing recipes."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=True)


def _check_name(what: str, name: str) -> None:
    if not isinstance(name, str) or not _SAFE.fullmatch(name):
        raise ValueError(f"cache {what} {name!r} must match {_SAFE.pattern}")


class Cache:
    """A cache rooted at ``root`` (created on first write)."""

    def __init__(self, root: str | os.PathLike) -> None:
        self.root = Path(root)

    def __repr__(self) -> str:
        return f"Cache({str(self.root)!r})"

    # -- keys --------------------------------------------------------------------
    @staticmethod
    def describe(
        node_name: str, implementation: str, version: int, params: dict, input_keys: dict[str, str]
    ) -> dict[str, Any]:
        """The recipe that :meth:`cache_key` hashes."""
        return {
            "node": node_name,
            "implementation": implementation,
            "version": version,
            "params": params,
            "inputs": dict(input_keys),
        }

    @staticmethod
    def cache_key(
        node_name: str, implementation: str, version: int, params: dict, input_keys: dict[str, str]
    ) -> str:
        """sha256 hex of the canonical JSON of the recipe."""
        recipe = Cache.describe(node_name, implementation, version, params, input_keys)
        return hashlib.sha256(canonical_json(recipe).encode("ascii")).hexdigest()

    # -- layout ------------------------------------------------------------------
    def entry_dir(self, node: str, key: str) -> Path:
        _check_name("node name", node)
        _check_name("key", key)
        return self.root / node / key

    def __contains__(self, item: tuple[str, str]) -> bool:
        node, key = item
        return (self.entry_dir(node, key) / "meta.json").is_file()

    def keys(self, node: str) -> list[str]:
        """Keys of the complete-looking entries of ``node`` (temporary folders skipped)."""
        d = self.root / node
        if not d.is_dir():
            return []
        return sorted(p.name for p in d.iterdir() if p.is_dir() and not p.name.startswith("."))

    # -- reading -----------------------------------------------------------------
    def meta(self, node: str, key: str) -> dict | None:
        """The entry's ``meta.json``, or ``None`` if absent or unreadable."""
        path = self.entry_dir(node, key) / "meta.json"
        try:
            with open(path, encoding="utf-8") as f:
                meta = json.load(f)
        except FileNotFoundError:
            return None
        except (OSError, ValueError) as exc:
            log.warning("%s: unreadable cache meta %s (%s)", node, path, exc)
            return None
        return meta if isinstance(meta, dict) else None

    def get(self, node: str, key: str) -> dict[str, Any] | None:
        """The stored outputs ``{port: value}`` (arrays read-only), or ``None`` on a miss."""
        entry = self.load(node, key)
        return None if entry is None else entry[0]

    def load(self, node: str, key: str) -> tuple[dict[str, Any], dict[str, Any]] | None:
        """The stored outputs and the entry's ``meta.json``, or ``None`` on a miss."""
        d = self.entry_dir(node, key)
        if not d.is_dir():
            return None
        try:
            with open(d / "meta.json", encoding="utf-8") as f:
                meta = json.load(f)
            if not isinstance(meta, dict) or meta.get("key") != key:
                raise ValueError("meta.json does not describe this key")
            with open(d / "values.json", encoding="utf-8") as f:
                values = json.load(f)
            if not isinstance(values, dict) or values.get("format") != FORMAT:
                raise ValueError(f"values.json format is not {FORMAT}")
            with np.load(d / "artifacts.npz", allow_pickle=False) as npz:
                arrays = {name: npz[name] for name in npz.files}
            outputs = codec.decode(values["outputs"], arrays)
            if not isinstance(outputs, dict):
                raise ValueError("values.json does not hold a dict of outputs")
            return outputs, meta
        except Exception as exc:  # any damage means "recompute", never "crash"
            log.warning("%s: ignoring corrupt cache entry %s (%s: %s)", node, d, type(exc).__name__, exc)
            self._discard(d)
            return None

    def discard(self, node: str, key: str) -> None:
        """Remove the entry ``(node, key)`` (a no-op if there is none), e.g. one its reader
        rejected, so that the recomputed value can take its place."""
        self._discard(self.entry_dir(node, key))

    def _discard(self, d: Path) -> None:
        """Move a damaged entry aside (atomically) and delete it, so a rerun can replace it."""
        trash = d.with_name(f".corrupt-{d.name}-{secrets.token_hex(4)}")
        try:
            os.rename(d, trash)
        except OSError:
            return
        shutil.rmtree(trash, ignore_errors=True)

    # -- writing -----------------------------------------------------------------
    def put(self, node: str, key: str, outputs: dict[str, Any], meta: dict[str, Any]) -> Path:
        """Store ``outputs`` under ``(node, key)``; returns the entry folder.

        ``meta`` is written to ``meta.json`` with ``key``, ``format`` and (if missing)
        ``created`` filled in. Raises ``TypeError`` if a value cannot be serialised
        (before touching the disk) and ``OSError`` if the disk write fails.
        """
        target = self.entry_dir(node, key)
        structure, arrays = codec.encode(dict(outputs), where=f"outputs of node '{node}'")
        meta = dict(meta)
        meta.setdefault("created", _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"))
        meta.update(key=key, format=FORMAT)
        meta_text = json.dumps(meta, indent=2, sort_keys=False, default=codec_default)
        values_text = json.dumps({"format": FORMAT, "outputs": structure}, allow_nan=False)

        target.parent.mkdir(parents=True, exist_ok=True)
        scratch.sweep(target.parent, ".tmp-")
        tmp = scratch.create(target.parent, ".tmp-")
        try:
            with open(tmp / "artifacts.npz", "wb") as f:
                np.savez(f, **arrays)
            (tmp / "values.json").write_text(values_text, encoding="utf-8")
            # meta.json last: its presence marks a complete entry even before the rename.
            (tmp / "meta.json").write_text(meta_text, encoding="utf-8")
            try:
                os.rename(tmp, target)
            except OSError:
                if not target.exists():
                    raise
                log.debug("%s: entry %s already written by another run; keeping that one", node, key[:12])
        finally:
            if tmp.exists():
                shutil.rmtree(tmp, ignore_errors=True)
        return target


def codec_default(obj: Any) -> Any:
    """``json.dumps`` fallback for meta: numpy scalars become Python numbers."""
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"meta value of type {type(obj).__name__} is not JSON-able")
