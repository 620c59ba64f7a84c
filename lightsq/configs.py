"""Where lightsq's Hydra configs are: the package ``lightsq.conf``.

In a checkout it is the repository's top-level ``conf/``, mapped into the package by
setuptools' ``package-dir`` (the editable install included); in an installed wheel it is
``lightsq/conf/`` beside the code. Either way it is found by importing it, never through
the source tree, so the CLI, the Python API and the benchmark run from any folder.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

from .errors import ConfigError

CONFIG_PACKAGE = "lightsq.conf"


def config_dir() -> Path:
    """The folder holding ``config.yaml``, ``pipeline/``, ``stage/`` and ``bench.yaml``.

    Raises
    ------
    ConfigError
        When the package is missing (lightsq imported from a bare source tree, not
        installed).
    """
    spec = importlib.util.find_spec(CONFIG_PACKAGE)
    if spec is None or not spec.submodule_search_locations:
        raise ConfigError(f"{CONFIG_PACKAGE}: lightsq's configs are not installed "
                          "(install lightsq, e.g. pip install -e .)")
    return Path(next(iter(spec.submodule_search_locations)))


def pipeline_names() -> list[str]:
    """The pipeline configs there are (``pipeline/*.yaml``), sorted."""
    return sorted(p.stem for p in (config_dir() / "pipeline").glob("*.yaml"))
