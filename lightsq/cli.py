"""``lightsq``: abstract one mesh into superquadrics (a Hydra app).

    lightsq mesh.glb pipeline=carve hydra.run.dir=outputs/chair
    lightsq input=mesh.glb pipeline=carve            # the same

With no arguments it abstracts the sample mesh shipped inside the package. Hydra stays at
this edge; the job itself is :func:`lightsq.app.run_job`. The configs are found as the
package ``lightsq.conf`` (:mod:`lightsq.configs`); ``--config-dir DIR`` adds a folder of
one's own.
"""

from __future__ import annotations

import logging
import shutil
import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from .app import run_job, summary
from .configs import config_dir
from .errors import LightSQError
from .overrides import command_line

log = logging.getLogger("lightsq")
_CONF = str(config_dir())

@hydra.main(config_path=_CONF, config_name="config", version_base=None)
def _app(cfg: DictConfig) -> None:
    run_dir = Path(HydraConfig.get().runtime.output_dir)
    try:
        job = run_job(cfg, run_dir)
    except LightSQError as err:
        print(f"lightsq: error: {err}", file=sys.stderr)
        # main() made sure the folder is new: it holds only Hydra's records of this run.
        logging.shutdown()
        shutil.rmtree(run_dir, ignore_errors=True)
        raise SystemExit(1)
    print(summary(job))


def _explicit_run_dir(argv) -> Path | None:
    for arg in argv:
        if arg.startswith("hydra.run.dir="):
            return Path(arg.split("=", 1)[1]).expanduser()
    return None


def main() -> None:
    """Console entry point; ``lightsq view RUN_DIR`` hands off to the viewer."""
    if len(sys.argv) > 1 and sys.argv[1] == "view":
        from .viewer.cli import main as view_main

        raise SystemExit(view_main(sys.argv[2:]))
    sys.argv[1:] = command_line(sys.argv[1:])  # a leading mesh path, physics=true
    target = _explicit_run_dir(sys.argv[1:])
    if target is not None and target.exists() and any(target.iterdir()):
        print(f"lightsq: error: {target}: run folder already exists and is not empty "
              "(choose another hydra.run.dir; nothing was written)", file=sys.stderr)
        raise SystemExit(1)
    _app()


if __name__ == "__main__":
    main()
