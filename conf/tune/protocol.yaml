# @package _global_
# The tuning protocol, the same for every controller (python -m wmr_exp +tune=NAME, NAME any
# controller preset): one budget, one seeded TPE sampler, one training set, one objective. The
# search ranges are declared by the loops' parameter dataclasses (num(..., search=(low, high,
# scale))), not here; conf/tune/NAME.yaml, where there is one, only adds a preset's choices
# (tune.parts, tune.fixed). The study is wmr_exp's Optuna sweeper (hydra_plugins/wmr_exp_tuner),
# selected on the command line by wmr_exp.cli (conf/config.yaml's own choice would win over
# an override in this file); its journal is outputs/tune/NAME/study.log.

tune:
  n_trials: 100       # trials per controller: the same budget for every controller
  seed: 0             # seed of the TPE sampler
  batch: 2            # trials asked and launched at once (the launcher runs them in parallel)
  parts: [inner]      # the loops whose gains are searched: a preset on (15) keeps the paper's outer gains
  fixed: []           # controller keys kept at the preset's value (structural choices)
  trial: null         # set for each trial's job by the sweeper (its Optuna trial number)
  train:
    # the main job's scenarios (conf/sweep/disturbance.yaml: scenario=drawn, every part's
    # parameters and q(0) drawn per seed, 60 s) on seeds >= 1000; every evaluation sweep uses
    # seeds below 1000, so no training run is an evaluation run
    scenarios:
      none: ["scenario=drawn", "disturbance=none"]
      step: ["scenario=drawn", "disturbance=step"]
      sinusoidal: ["scenario=drawn", "disturbance=sinusoidal"]
      param_mismatch: ["scenario=drawn", "disturbance=param_mismatch"]
      measurement_noise: ["scenario=drawn", "disturbance=measurement_noise"]
      saturation: ["scenario=drawn", "disturbance=saturation"]
      step_random_mismatch: ["scenario=drawn", "disturbance=[step,random,param_mismatch]"]
    seeds: [1000, 1001]
  objective:
    # J_run = sum of weight x metric (SPEC §6.1) for an ok run; penalty for a diverged, lost
    # or failed one; a trial's objective is the mean of J_run over its training runs
    terms:
      iae_pos_post: 1.0       # m s: post-transient tracking
      control_effort: 1.0e-4  # (m s) per (N^2 m^2 s)
      chatter_rms: 0.01       # (m s) per (N m)
    penalty: 100.0

sim:
  duration: 60.0      # the main job's horizon: the plain adaptation's drift shows (SPEC §6.1 window [5 s, 60 s))
sweep:
  name: tune_${controller.name}
  report: false       # the study's product is the tuned preset (outputs/tuned/); evaluate it with a sweep
output:
  mcap: false         # training runs keep their parquet series and metrics; no Foxglove file

hydra:
  mode: MULTIRUN
  sweep:
    dir: outputs/tune/${controller.name}
    subdir: trial_${hydra.job.num}
  sweeper:
    study_name: tune_${controller.name}
    n_trials: ${tune.n_trials}
    n_jobs: ${tune.batch}
    seed: ${tune.seed}
