# @package _global_
# The main job: every controller preset on the paper's circle, without a disturbance, under five
# disturbance kinds and one combination (step + band-limited noise + mismatch), as evidence:
# every scenario stochastic (each seed draws the disturbance's parameters from their ranges and
# q(0) around the paper's), 14 seeds (the fewest with which Holm-corrected p < 0.05 is reachable
# over the report's ~250 tests, 6 presets against paper x 7 scenarios x 6 metrics:
# 2^-13 x 252 = 0.031), 60 s (long enough for the plain adaptation's drift to show). The other
# kinds alone (constant, random, payload, friction) are in +sweep=stress. No MCAP
# (timeseries.parquet has every sample; re-run one run with output.mcap=true to view it in
# Foxglove). 686 runs (7 presets): Hydra's per-job cost, not the 60 s simulations (~20 ms
# each), is what bounds their number.
defaults:
  - override /scenario: drawn
sweep:
  name: disturbance
  report: true
report:
  verdict_runs: true   # the paper's setup at 20 s, (15) with the ideal inner loop, dt = 2 ... 0.2 ms (14 runs)
sim:
  duration: 60.0
output:
  mcap: false
hydra:
  mode: MULTIRUN
  sweep:
    dir: outputs/sweeps/${sweep.name}
  sweeper:
    params:
      controller: ${sweep.controllers}   # controllers=tuned: the presets and their tuned versions
      disturbance: none,step,sinusoidal,param_mismatch,measurement_noise,saturation,[step,random,param_mismatch]
      seed: range(14)
