"""``lightsq-bench``: every (mesh x pipeline) as one job of a Hydra multirun, and a report.

    lightsq-bench data=DIR_OR_GLOB pipelines=[carve,mps] out=DIR
    lightsq-bench data=DIR hydra/launcher=bench_ray        # or bench_slurm, bench_submitit_local

A Hydra app on the packaged ``bench.yaml`` (which includes the ``lightsq`` config, so every
lightsq override applies to all jobs). ``hydra.mode`` is ``MULTIRUN`` there: no ``-m``.
The sweep (``hydra.sweeper.params``) is ``pipeline x mesh``, worked out from ``data`` and
``pipelines`` by the resolvers of :mod:`lightsq.bench.resolvers`; the jobs run through
the configured Hydra launcher plugin (joblib by default); each job is
:func:`lightsq.bench.job.run_bench_job`; the report is written by the
:class:`~lightsq.bench.callbacks.BenchReport` callback when the sweep ends.
"""

from __future__ import annotations

import hydra

from lightsq.bench import resolvers  # noqa: F401  (before Hydra composes the config)
from lightsq.bench.job import run_bench_job
from lightsq.configs import config_dir


def main() -> None:
    """Console entry point."""
    # Decorate here, not at module level: the launchers pickle the task function, and
    # lightsq.bench.job.run_bench_job pickles by reference.
    hydra.main(config_path=str(config_dir()), config_name="bench", version_base=None)(run_bench_job)()


if __name__ == "__main__":
    main()
