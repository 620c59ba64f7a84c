"""Hydra override strings from plain values, and the ``lightsq`` command line's shorthands.

Hydra's override grammar gives meaning to spaces, quotes, brackets, commas, ``=`` and
``${`` in a value, and its lexer rejects some non-ASCII characters unquoted; a path goes
through :func:`quote` so that any file name reads back unchanged.
"""

from __future__ import annotations

import os
import re

# Hydra's flags that take a value as the next argument (``--config-dir DIR``).
_VALUE_FLAGS = frozenset({"--config-path", "-cp", "--config-name", "-cn", "--config-dir", "-cd",
                          "--cfg", "-c", "--package", "-p", "--experimental-rerun"})
# ``~key`` deletes a config key: an override, although it has no ``=``.
_DELETION = re.compile(r"~[A-Za-z_][\w.]*")
# ``physics=true`` is short for ``physics.enabled=true`` (``physics`` holds its settings).
_SWITCHES = ("physics",)


def quote(value: str) -> str:
    """``value`` as a single-quoted Hydra override value that reads back unchanged.

    Inside quotes Hydra unescapes backslashes only before a quote or at the end, and
    OmegaConf still resolves ``${...}``: those backslash runs are doubled, quotes and
    ``${`` escaped; any other character (spaces, non-ASCII, ``=,[]``) stands as it is.
    """
    value = re.sub(r"(\\*)(?='|\$\{|$)", lambda m: m.group(1) * 2, value)
    return "'" + value.replace("'", "\\'").replace("${", "\\${") + "'"


def literal(value) -> str:
    """A Python value as an override value: ``None`` -> ``null``, bools lower case, lists
    bracketed, paths quoted, anything else as ``str`` gives it."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(literal(x) for x in value) + "]"
    if isinstance(value, os.PathLike):
        return quote(os.fspath(value))
    return str(value)


def expand_switches(overrides) -> list[str]:
    """``physics=true`` -> ``physics.enabled=true``; other overrides unchanged."""
    out = []
    for item in overrides:
        key, eq, value = item.partition("=")
        out.append(f"{key}.enabled={value}" if eq and key in _SWITCHES else item)
    return out


def is_mesh_argument(arg: str) -> bool:
    """Whether a positional command-line argument names the input mesh: an existing path,
    or anything that is not an override (``key=value``, ``~key``)."""
    if os.path.exists(os.path.expanduser(arg)):
        return True
    return "=" not in arg and not _DELETION.fullmatch(arg)


def command_line(argv) -> list[str]:
    """Hydra's arguments for ``lightsq``'s: the first positional argument, when it names a
    mesh (:func:`is_mesh_argument`), becomes ``input=<quoted path>``; switches expand.

    >>> command_line(["my chair.glb", "pipeline=carve"])
    ["input='my chair.glb'", 'pipeline=carve']
    """
    args = list(argv)
    i = 0
    while i < len(args) and args[i].startswith("-"):
        i += 2 if args[i] in _VALUE_FLAGS else 1
    if i < len(args) and is_mesh_argument(args[i]):
        args[i] = "input=" + quote(args[i])
    return expand_switches(args)
