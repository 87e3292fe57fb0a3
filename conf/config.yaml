# wmr_exp: one run of the paper's setup (Ye & Wang 2020, section 5) unless overridden.
defaults:
  - controller: paper
  - trajectory: circle
  - disturbance: none
  - plant: paper
  - sim: default
  - controllers: default      # the controllers a sweep compares (controllers=tuned adds the tuned presets)
  - scenario: fixed
  - metrics: default
  - override hydra/sweeper: wmr_exp   # Hydra's basic sweeper's grid, checking jobs without composing each twice
  - override hydra/launcher: wmr_exp  # batches on local processes, each job composed once a combination of groups
  - override hydra/job_logging: wmr_exp   # the log file opened only when a job logs
  - _self_

seed: 0

output:
  series_dtype: float32   # timeseries.parquet precision (float64 for bit-exact series; metrics always use float64)
  mcap: true              # write run.mcap for Foxglove
  log_rate_hz: 10.0       # MCAP log rate (viewing; full-rate data is in timeseries.parquet); 0 = every sample

sweep:
  name: null              # set by conf/sweep/NAME.yaml (python -m wmr_exp +sweep=NAME)
  report: true            # render report.html / report.pdf when a multirun ends
  presets: paper,paper_deadzone,no_adapt,kanayama_only,classic_smc,classic_smc_bl,super_twisting   # the presets compared
  # sweep.controllers, what the sweep files sweep, is set by conf/controllers/ (controllers=...)

report:                   # read by the sweep's report (wmr_exp.report.settings); not part of a run
  reference: null         # the controller the report centres on; null: paper when in the sweep, else its first
  claims: auto            # the paper's claims section: auto (when the sweep has the paper's presets) | on | off
  verdict_runs: false     # true: the report runs the few extra runs its verdicts need (wmr_exp.report.verdict_runs)

cache:
  force: false            # true: redo every run of a sweep instead of reusing finished ones

limits:
  run_memory_gb: 4.0      # a run needing more (sim.duration / sim.dt samples, ~600 B each) is refused before it starts
  max_jobs: 100000        # a multirun with more jobs is refused before its grid is made

hydra:
  output_subdir: null     # the job writes .hydra/ itself (wmr_exp.cli.run_job: atomically, under the run's lock)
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
    # a readable, deterministic folder per sweep (its overrides and their hash) and per run: re-running the
    # command resumes the sweep (wmr_exp.experiment.sweep.plan.adhoc_sweep_name)
    dir: outputs/multirun/${wmr_sweep_name:${hydra.overrides.task}}
    subdir: ${hydra.job.override_dirname}
  callbacks:
    wmr_exp_sweep:
      _target_: wmr_exp.callback.SweepCallback
