"""``lightsq``: abstract one mesh into superquadrics (a Hydra app).

    lightsq mesh.glb pipeline=carve hydra.run.dir=outputs/chair
    lightsq input=mesh.glb pipeline=carve            # the same

With no arguments it abstracts the sample mesh shipped inside the package. Hydra stays at
this edge; the job itself is :func:`lightsq.app.run_job`. The configs are found as the
package ``lightsq.conf`` (:mod:`lightsq.configs`); ``--config-dir DIR`` adds a folder of
one's own.

The settings and the run folder are decided before Hydra starts: :func:`main` composes
the configuration exactly as Hydra will, checks its settings (:mod:`lightsq.settings`),
resolves ``hydra.run.dir`` from it, refuses a folder that is in
use, and points Hydra at a scratch folder of its own beside it, which the job publishes
by a rename when it succeeds and removes when it fails (see :mod:`lightsq.runfolder`).
"""

from __future__ import annotations

import dataclasses
import logging
import sys
from pathlib import Path

import hydra
from hydra import compose, initialize_config_dir
from hydra.core.hydra_config import HydraConfig
from hydra.errors import HydraException
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from . import runfolder, settings
from .errors import ConfigError, LightSQError, OutputError
from .configs import config_dir
from .overrides import command_line, quote

log = logging.getLogger("lightsq")
_CONF = str(config_dir())


@hydra.main(config_path=_CONF, config_name="config", version_base=None)
def _app(cfg: DictConfig) -> None:
    from .app import run_job, summary  # here, so a refused run never pays its imports

    folder = Path(HydraConfig.get().runtime.output_dir)
    target = runfolder.target_of(folder)  # None where Hydra made the folder (--multirun)
    try:
        job = run_job(cfg, folder)
        if target is not None:
            runfolder.publish(folder, target)
            job = dataclasses.replace(job, run_dir=target)
    except OSError as err:
        _fail(OutputError(target or folder, f"cannot write the run's files: {err.strerror or err}"),
              folder)
    except LightSQError as err:
        _fail(err, folder)
    print(summary(job))


def _fail(err: LightSQError, folder: Path) -> None:
    print(f"lightsq: error: {err}", file=sys.stderr)
    logging.shutdown()  # Hydra's log file in the folder is closed before it goes
    runfolder.discard(folder)
    raise SystemExit(1)


def resolved_config(overrides: list[str]) -> DictConfig:
    """The configuration Hydra composes from ``overrides``, its ``hydra`` node included.

    Raises
    ------
    ConfigError
        An override Hydra refuses (bad syntax, unknown key or group), in one line.
    """
    try:
        with initialize_config_dir(config_dir=_CONF, version_base=None):
            cfg = compose(config_name="config", overrides=overrides, return_hydra_config=True)
    except (HydraException, OmegaConfBaseException) as err:
        raise ConfigError(_one_line(err)) from None
    HydraConfig.instance().set_config(cfg)  # for ${hydra:...} in the run dir
    return cfg


def run_dir(cfg: DictConfig) -> Path:
    """The absolute run folder ``hydra.run.dir`` resolves to (relative to the cwd, as Hydra)."""
    try:
        value = OmegaConf.select(cfg, "hydra.run.dir", throw_on_missing=True)
    except OmegaConfBaseException as err:
        raise ConfigError(f"hydra.run.dir: cannot be resolved ({_one_line(err)})") from None
    if value in (None, ""):
        raise ConfigError("hydra.run.dir: must name a folder")
    return Path(str(value)).absolute()


def searchpath_overrides(argv: list[str]) -> list[str]:
    """``--config-dir DIR`` (``-cd DIR``, ``--config-dir=DIR``) as the override it amounts
    to, ``hydra.searchpath=[file://DIR]``, so the run folder is claimed for such a run too.
    """
    out, dirs, i = [], [], 0
    while i < len(argv):
        arg = argv[i]
        if arg in ("--config-dir", "-cd") and i + 1 < len(argv):
            dirs.append(argv[i + 1])
            i += 2
            continue
        if arg.startswith("--config-dir="):
            dirs.append(arg.split("=", 1)[1])
        else:
            out.append(arg)
        i += 1
    if dirs:
        paths = ",".join(quote("file://" + str(Path(d).expanduser().absolute())) for d in dirs)
        out.append(f"hydra.searchpath=[{paths}]")
    return out


def _one_line(err: Exception) -> str:
    return " ".join(line.strip() for line in str(err).splitlines() if line.strip())


def main() -> None:
    """Console entry point; ``lightsq view RUN_DIR`` hands off to the viewer."""
    argv = sys.argv[1:]
    if argv[:1] == ["view"]:
        from .viewer.cli import main as view_main

        raise SystemExit(view_main(argv[1:]))
    argv = searchpath_overrides(command_line(argv))  # a leading mesh path, physics=true
    if any(arg.startswith("-") for arg in argv):
        _app()  # Hydra's own flags (--help, --cfg, --multirun, ...): Hydra decides
        return
    try:
        cfg = resolved_config(argv)
        settings.check(cfg)
        target = run_dir(cfg)
        runfolder.check(target)
        folder = runfolder.stage(target)
    except LightSQError as err:
        print(f"lightsq: error: {err}", file=sys.stderr)
        raise SystemExit(1) from None
    sys.argv = [sys.argv[0], *argv, "++hydra.run.dir=" + quote(str(folder))]
    try:
        _app()
    finally:
        runfolder.discard(folder)  # still there only if Hydra stopped before the job ended


if __name__ == "__main__":
    main()
