# wmr_exp: one run of the paper's setup (Ye & Wang 2020, section 5) unless overridden.
defaults:
  - controller: paper
  - trajectory: circle
  - disturbance: none
  - plant: paper
  - sim: default
  - scenario: fixed
  - metrics: default
  - override hydra/sweeper: wmr_exp   # Hydra's basic sweeper, checking jobs without composing each twice
  - _self_

seed: 0

output:
  series_dtype: float32   # timeseries.parquet precision (float64 for bit-exact series; metrics always use float64)
  mcap: true              # write run.mcap for Foxglove
  log_rate_hz: 10.0       # MCAP log rate (viewing; full-rate data is in timeseries.parquet); 0 = every sample

sweep:
  name: null              # set by conf/sweep/NAME.yaml (python -m wmr_exp +sweep=NAME)
  report: true            # render report.html / report.pdf when a multirun ends

cache:
  force: false            # true: redo every run of a sweep instead of reusing finished ones

hydra:
  job:
    name: wmr_exp
    chdir: false
    config:
      override_dirname:
        exclude_keys: ${wmr_non_run_keys:}   # wmr_exp.names.non_run_override_keys
  help:
    app_name: wmr_exp
  run:
    dir: outputs/runs/${now:%Y-%m-%d_%H-%M-%S}_${controller.name}
  sweep:
    # a readable, deterministic folder per run: re-running the command resumes the sweep
    dir: outputs/multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.override_dirname}
  callbacks:
    wmr_exp_sweep:
      _target_: wmr_exp.callback.SweepCallback
