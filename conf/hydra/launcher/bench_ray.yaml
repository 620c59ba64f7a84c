# lightsq-bench on Ray (hydra-ray-launcher; pip install 'lightsq[ray]'):
#   lightsq-bench data=... hydra/launcher=bench_ray                      # a local Ray instance
#   RAY_ADDRESS=auto lightsq-bench data=... hydra/launcher=bench_ray     # join this node's cluster
#   lightsq-bench data=... hydra/launcher=bench_ray hydra.launcher.ray.init.address=ray://head:10001
# On a cluster, `data`, `out` and `cache.dir` must be on a file system every node shares
# (the report reads the jobs' run folders), and every node needs lightsq installed.
defaults:
  - ray
  - _self_

ray:
  init:
    # null: start Ray here (or join $RAY_ADDRESS); "auto": the cluster this node is in.
    address: null
    # CPUs of a Ray instance started here (null: all); must stay null when joining a cluster.
    num_cpus: null
    include_dashboard: false
    # The launcher sets a small object store when this is absent, which Ray refuses when
    # joining a running cluster; jobs pass only configs and rows through it.
    object_store_memory: null
  remote:
    num_cpus: 1     # one job per CPU, as with joblib
    max_retries: 0  # a job that died is a failed row, not a rerun
