# lightsq-bench through Submitit's local executor: bench_slurm.yaml's resources, jobs run
# as processes on this machine. Submitit starts every job of a batch at once, so the
# sweeper hands them over in batches:
#   lightsq-bench data=... hydra/launcher=bench_submitit_local hydra.sweeper.max_batch_size=2
defaults:
  - submitit_local
  - _self_

timeout_min: 120
cpus_per_task: 1
mem_gb: 8
tasks_per_node: 1
nodes: 1
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
