# wmr_exp: one run of the paper's setup (Ye & Wang 2020, section 5) unless overridden.
defaults:
  - controller: paper
  - trajectory: circle
  - disturbance: none
  - plant: paper
  - sim: default
  - _self_

seed: 0

output:
  series_dtype: float32   # timeseries.parquet precision (float64 for bit-exact series; metrics always use float64)
  mcap: true              # write run.mcap for Foxglove
  log_rate_hz: 50.0       # MCAP log rate; 0 = every control sample

hydra:
  job:
    chdir: false
  run:
    dir: outputs/runs/${now:%Y-%m-%d_%H-%M-%S}_${controller.name}
  sweep:
    dir: outputs/sweeps/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
