# lightsq-bench on SLURM (hydra-submitit-launcher; pip install 'lightsq[slurm]'): one array
# task per job.
#   lightsq-bench data=... hydra/launcher=bench_slurm hydra.launcher.partition=cpu
# `data`, `out` and `cache.dir` must be on a file system the compute nodes share.
# bench_submitit_local.yaml has the same resources and runs the jobs on this machine
# through Submitit (what the tests use).
defaults:
  - submitit_slurm
  - _self_

timeout_min: 120
cpus_per_task: 1     # a job pins BLAS to bench.threads threads (1)
mem_gb: 8            # the 100^3 pipelines peak near 1-2 GB on generated meshes
tasks_per_node: 1
nodes: 1
partition: null
array_parallelism: 256
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
