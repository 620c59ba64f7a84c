# lightsq-bench: every (mesh x pipeline) as one job of a Hydra multirun, then a report.
#   lightsq-bench data=../shared/data exclude=[reference/*] pipelines=[carve,mps] out=outputs/bench/all
# Any lightsq setting applies to every job (stage.voxelize.resolution=64, cache.dir=...);
# hydra/launcher=bench_ray or bench_slurm runs the jobs on a Ray cluster or on SLURM.
defaults:
  - config                          # the lightsq config: pipeline, stages, cache, seed
  - override hydra/launcher: bench_joblib
  - _self_

# Meshes: a folder (searched recursively), a glob ('meshes/**/*.glb'), a file, or a list
# of them. A mesh is named by its path relative to the common folder of the entries.
data: null
# fnmatch patterns on mesh names to leave out, e.g. [reference/*].
exclude: []
# Pipeline configs (conf/pipeline/<name>.yaml) to compare, or `all`.
pipelines: all
# Primitive budgets to sweep, e.g. [8,16,32,null] (null: no budget): every pipeline runs
# once per budget, reported as `<pipeline>@K`, with plots/budget_iou.png (mean IoU against
# mean N). null: the one top-level max_primitives.
budgets: null
# The benchmark folder: results.csv, summary.md, plots/, contact_sheet.png, runs/.
# Rerunning into the same folder replaces its results (the stage cache makes it quick).
out: outputs/bench/${now:%Y-%m-%d_%H-%M-%S}

# Every job also scores IoU and OR on a 96^3 check grid (conf/stage/evaluate), beside the
# fit grid's: a setting tuned on the fit grid's centres alone can suit only them.
stage:
  evaluate:
    check_resolution: 96

bench:
  # Render preview.png (input | primitives) in each job (needs a renderer; skipped with a
  # warning where there is none) and compose contact_sheet.png from them.
  preview: true
  preview_size: 256
  # raycast: Open3D's CPU ray casting (lightsq.io.raycast). offscreen: Open3D's offscreen
  # renderer (Filament; software Vulkan on CPU) -- with every core busy running jobs it
  # rarely finishes a frame in time (0 of 6 within 25 s here). auto: offscreen, then raycast.
  renderer: raycast
  contact_sheet: true
  plots: true
  # Stop a job after this many seconds (its row says so); null: no limit.
  timeout_s: null
  # BLAS, OpenMP and numba threads per job; jobs run in parallel, one per core by default.
  threads: 1

# Set per job by the sweep: the mesh's name (see `data`).
mesh: null

hydra:
  mode: MULTIRUN
  job:
    name: bench
    chdir: false
  job_logging:
    handlers:
      console:
        level: INFO   # the sweep's own lines (lightsq's config shows warnings only)
  help:
    app_name: lightsq-bench
    template: |
      lightsq-bench: every (mesh x pipeline) as one job of a Hydra multirun, then a report.

      Usage: lightsq-bench data=DIR_OR_GLOB [pipelines=[lightsq,carve,mps]] [out=DIR] [KEY=VALUE ...]

        data=...                  a folder (searched recursively), a glob, a file or a list of them
        exclude=[reference/*]     fnmatch patterns on mesh names to leave out
        pipelines=all             pipeline configs to compare
        budgets=[8,16,null]       each pipeline once per primitive budget (null: none)
        out=DIR                   results.csv, summary.md, plots/, contact_sheet.png, runs/
        hydra/launcher=bench_ray  or bench_slurm: run the jobs on a Ray cluster or on SLURM
        any lightsq option        applies to every job (stage.voxelize.resolution=64 ...)

      Config groups and their options:
      $APP_CONFIG_GROUPS
  sweep:
    dir: ${lightsq.abspath:${out},${hydra.runtime.cwd}}
    subdir: runs/${lightsq.label:${hydra.runtime.choices.pipeline},${max_primitives}}/${lightsq.slug:${mesh}}
  sweeper:
    params:
      # Pipeline-major order: the second pipeline on a mesh finds voxelize in the cache.
      pipeline: ${lightsq.sweep_pipelines:${pipelines}}
      # Budget before mesh: a mesh's later budgets find every stage before budget cached.
      max_primitives: ${lightsq.sweep_budgets:${budgets},${max_primitives}}
      mesh: ${lightsq.sweep_meshes:${data},${exclude}}
  callbacks:
    bench_report:
      _target_: lightsq.bench.callbacks.BenchReport
      progress_interval_s: 1.0
