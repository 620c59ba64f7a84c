"""Check a resolved run configuration before any work: every stage parameter's type, every
number's range.

Types come from the stage dataclasses' annotations (``int`` takes integers only, ``float``
any finite real number, ``bool`` true/false); a parameter that is itself a config
dataclass (a stage's ``fit: FitConfig``, usually ``${fit}``) has its fields checked the
same way, each named by the key it comes from (``fit.w (through stage.block.fit.w)``).
Every number must be finite and not negative, except where :data:`RANGES` says
otherwise; :data:`RANGES` also bounds the settings whose size is memory: the grids are
``resolution³`` voxels, and each grid-sized array takes ``8 · resolution³`` bytes
(134 MB at the maximum, 256; the pipeline holds several at once).
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing

from hydra.utils import get_class
from omegaconf import DictConfig, OmegaConf

from .errors import ConfigError

#: Largest voxel grid per axis (memory grows with its cube).
MAX_RESOLUTION = 256
#: ``config key -> (lowest, highest)`` where not ``[0, inf)``; ``None`` leaves a side open.
RANGES = {
    "seed": (0, None),
    "max_primitives": (1, None),
    "stage.budget.max_primitives": (1, None),
    "stage.voxelize.resolution": (8, MAX_RESOLUTION),
    "stage.multiscale.max_resolution": (8, MAX_RESOLUTION),
    "stage.evaluate.check_resolution": (8, MAX_RESOLUTION),
    "stage.convex_split.max_convex_hull": (-1, None),
    "stage.canonicalize.max_normals": (1, None),
    "stage.export.n_lat": (3, 1024),
    "stage.export.n_lon": (3, 1024),
}


def check(cfg: DictConfig) -> None:
    """Raise :class:`ConfigError` naming the first setting of ``cfg`` that is out of type or range."""
    _number("seed", OmegaConf.select(cfg, "seed"), int, RANGES["seed"])
    budget = OmegaConf.select(cfg, "max_primitives")
    if budget is not None:
        _number("max_primitives", budget, int, RANGES["max_primitives"])
    for spec in cfg.pipeline.nodes:
        name = str(spec.name)
        stage_cfg = cfg.get("stage", {}).get(name)
        if stage_cfg is None or "_target_" not in stage_cfg:
            continue  # the pipeline builder names what is missing
        try:
            cls = get_class(str(stage_cfg._target_))
        except Exception as err:  # noqa: BLE001 - Hydra wraps the import error
            raise ConfigError(f"stage.{name}._target_: cannot import {stage_cfg._target_} "
                              f"({err.__class__.__name__})") from None
        if dataclasses.is_dataclass(cls):
            _fields(cls, stage_cfg, f"stage.{name}", None)


def _fields(cls: type, node: DictConfig, key: str, source: str | None) -> None:
    """The fields of dataclass ``cls`` set in ``node`` (the config at ``key``, which
    interpolates the one at ``source`` when not ``None``)."""
    hints = typing.get_type_hints(cls)
    for field in dataclasses.fields(cls):
        if field.name not in node:
            continue
        at = f"{key}.{field.name}"
        origin = _source(node, field.name)
        origin = origin or (f"{source}.{field.name}" if source else None)
        value = node[field.name]
        nested = _config_class(hints[field.name])
        if nested is not None and isinstance(value, DictConfig):
            _fields(nested, value, at, origin)
        else:
            _check(at, f"{origin} (through {at})" if origin else at, value, hints[field.name])


def _config_class(hint) -> type | None:
    """The dataclass an annotation names (``FitConfig``, ``PruneConfig | None``), or None."""
    union = typing.get_origin(hint) in (typing.Union, types.UnionType)
    kinds = [a for a in (typing.get_args(hint) if union else (hint,)) if a is not type(None)]
    if len(kinds) == 1 and isinstance(kinds[0], type) and dataclasses.is_dataclass(kinds[0]):
        return kinds[0]
    return None


def _source(node: DictConfig, field: str) -> str | None:
    """The key a setting is interpolated from (``fit`` for ``fit: ${fit}``), or None."""
    raw = node._get_node(field)._value()
    if isinstance(raw, str) and raw.startswith("${") and raw.endswith("}") and ":" not in raw:
        return raw[2:-1]
    return None


def _check(key: str, label: str, value, hint) -> None:
    """``value`` against the annotation ``hint`` when it is bool, int or float (or Optional)."""
    union = typing.get_origin(hint) in (typing.Union, types.UnionType)
    args = typing.get_args(hint) if union else (hint,)
    if value is None and type(None) in args:
        return
    kinds = [a for a in args if a is not type(None)]
    if len(kinds) != 1:  # a choice of types (a list or "auto"): the stage decides
        return
    if kinds[0] is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{label}: expected true or false, got {value!r}")
    elif kinds[0] in (int, float):
        _number(label, value, kinds[0], RANGES.get(key, (0, None)))


def _number(label: str, value, kind: type, bounds: tuple) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or (
            kind is int and not isinstance(value, int)):
        what = "an integer" if kind is int else "a number"
        raise ConfigError(f"{label}: expected {what}, got {value!r}")
    if not math.isfinite(value):
        raise ConfigError(f"{label}: must be finite, got {value!r}")
    low, high = bounds
    if (low is not None and value < low) or (high is not None and value > high):
        span = (f"between {low} and {high}" if high is not None else f"at least {low}")
        extra = (f" (memory grows with its cube: 8·{high}³ bytes per grid array)"
                 if high == MAX_RESOLUTION else "")
        raise ConfigError(f"{label}: must be {span}, got {value!r}{extra}")
