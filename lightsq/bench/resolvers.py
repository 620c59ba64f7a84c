"""OmegaConf resolvers that turn ``conf/bench.yaml``'s settings into Hydra's sweep.

``hydra.sweeper.params`` in ``conf/bench.yaml`` reads

* ``pipeline: ${lightsq.sweep_pipelines:${pipelines}}`` -> ``carve,mps``;
* ``mesh: ${lightsq.sweep_meshes:${data},${exclude}}`` -> ``'a.ply','b/c.glb'``, largest
  file first so that the longest jobs start first and the sweep ends sooner;
* ``max_primitives: ${lightsq.sweep_budgets:${budgets},${max_primitives}}`` -> ``8,16,null``
  (``budgets``, or the one ``max_primitives`` when there is no list);

and the run folders use ``${lightsq.label:${pipeline},${max_primitives}}`` (``lightsq@16``:
a budgeted run is reported as a pipeline of its own), ``${lightsq.slug:${mesh}}`` and
``${lightsq.abspath:...}``.
Registered on import (the Hydra task function and the callbacks import this module, so
launcher workers have them too).
"""

from __future__ import annotations

import os
from pathlib import Path

from omegaconf import ListConfig, OmegaConf

from lightsq.bench.meshes import find_meshes, slug
from lightsq import configs
from lightsq.overrides import quote


def pipeline_names(pipelines) -> list[str]:
    """``pipelines`` (a list, one name, or ``all``) checked against the configs there are."""
    have = configs.pipeline_names()
    if isinstance(pipelines, (list, tuple, ListConfig)):
        names = [str(p) for p in pipelines]
    else:
        names = [s.strip() for s in str(pipelines).split(",") if s.strip()]
    if names == ["all"]:
        return have
    missing = [n for n in names if n not in have]
    if missing or not names:
        raise ValueError(f"pipelines={names}: no config conf/pipeline/<name>.yaml for "
                         f"{', '.join(missing) or 'an empty list'} (there are: {', '.join(have)}; "
                         "or pipelines=all)")
    return list(dict.fromkeys(names))


def sweep_meshes(data, exclude=None) -> str:
    meshes = find_meshes(_plain(data), base=os.getcwd(), exclude=_plain(exclude) or ())
    meshes.sort(key=lambda m: (-m.path.stat().st_size, m.name))
    return ",".join(quote(m.name) for m in meshes)


def sweep_pipelines(pipelines) -> str:
    return ",".join(pipeline_names(_plain(pipelines)))


def budget_values(budgets, max_primitives=None) -> list[int | None]:
    """The budgets to sweep: ``budgets`` (a list of K, ``null`` for none), else the one
    ``max_primitives``; each K an integer of at least 1."""
    values, name = _plain(budgets), "budgets"
    if values is None:
        values, name = [_plain(max_primitives)], "max_primitives"
    elif not isinstance(values, (list, tuple)):
        values = [values]
    if not values:
        raise ValueError("budgets=[]: give at least one budget (or null for none)")
    out = []
    for k in values:
        if _is_none(k):
            out.append(None)
            continue
        if isinstance(k, bool) or not str(k).isdigit() or int(k) < 1:
            raise ValueError(f"{name}: {k!r} is not a primitive budget (an integer of at least 1, "
                             "or null for none)")
        out.append(int(k))
    return list(dict.fromkeys(out))


def sweep_budgets(budgets, max_primitives=None) -> str:
    return ",".join("null" if k is None else str(k) for k in budget_values(budgets, max_primitives))


def label(pipeline, max_primitives=None) -> str:
    """A job's name in the report: the pipeline, with ``@K`` when it ran with a budget."""
    k = _plain(max_primitives)
    return str(pipeline) if _is_none(k) else f"{pipeline}@{k}"


def _is_none(k) -> bool:
    """No budget: null, or its spelling as a swept string."""
    return k is None or str(k).lower() in ("null", "none")


def abspath(path, base) -> str:
    return str(Path(base, os.path.expanduser(str(path))).resolve())


def _plain(value):
    return OmegaConf.to_container(value) if isinstance(value, ListConfig) else value


def register() -> None:
    """Register the ``lightsq.*`` resolvers (idempotent)."""
    for name, fn in (("lightsq.sweep_meshes", sweep_meshes),
                     ("lightsq.sweep_pipelines", sweep_pipelines),
                     ("lightsq.sweep_budgets", sweep_budgets),
                     ("lightsq.label", label),
                     ("lightsq.slug", lambda name: slug(str(name))),
                     ("lightsq.abspath", abspath)):
        if not OmegaConf.has_resolver(name):
            OmegaConf.register_new_resolver(name, fn)


register()
