"""Errors a user can act on: each names the thing and the problem in one line."""

from __future__ import annotations


class LightSQError(Exception):
    """Base class; the CLI prints ``str(err)`` and exits non-zero, without a traceback."""


class PathError(LightSQError):
    """A problem with one file or folder: ``PathError(path, problem)`` reads
    ``"<path>: <problem>"``."""

    def __init__(self, path, problem: str):
        self.path = str(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")


class InputError(PathError):
    """A bad input file."""


class OutputError(PathError):
    """A run folder that cannot be made or written."""


class ConfigError(LightSQError):
    """An invalid configuration or pipeline wiring."""
