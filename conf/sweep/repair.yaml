# @package _global_
# Issue 24, the main part: the five repairs of the paper's law (paper_sigma, paper_emod,
# paper_proj, paper_qe, paper_bl) against paper, paper_deadzone and no_adapt over the main
# job's scenarios (conf/sweep/disturbance.yaml: scenario=drawn, every part's parameters and
# q(0) drawn per seed, 14 seeds, 60 s). 8 presets x 7 scenarios x 14 seeds = 784 runs.
# The whole study adds the time-step, frame-offset and parameter ladders on the paper's setup,
# which are grids of other shapes: python -m wmr_exp.pipeline repair (pipelines/repair.yaml).
# controllers=tuned adds each preset's tuned version (python -m wmr_exp +tune=NAME).
defaults:
  - override /scenario: drawn
sweep:
  name: repair
  report: true
  presets: paper,paper_deadzone,paper_sigma,paper_emod,paper_proj,paper_qe,paper_bl,no_adapt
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
      controller: ${sweep.controllers}
      disturbance: none,step,sinusoidal,param_mismatch,measurement_noise,saturation,[step,random,param_mismatch]
      seed: range(14)
