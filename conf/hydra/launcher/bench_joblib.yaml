# lightsq-bench's default launcher: joblib processes on this machine, one job per core.
# Each job still runs its work in a fresh child process (lightsq.bench.job), so the
# workers stay small and a crash is one failed row.
defaults:
  - joblib
  - _self_

n_jobs: -1          # -1: one worker per core
batch_size: 1       # jobs take seconds to minutes: hand them out one at a time
pre_dispatch: n_jobs
