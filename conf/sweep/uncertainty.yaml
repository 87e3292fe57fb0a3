# @package _global_
# Levels of parameter mismatch: true m and I scaled within +-bound (the same bound for
# both), r within +-5 %, drawn per seed; 5 controllers x 3 levels x 5 seeds.
defaults:
  - override /disturbance: param_mismatch
sweep:
  name: uncertainty
  report: true
disturbance:
  param_mismatch:
    bound_I: ${disturbance.param_mismatch.bound_m}
hydra:
  mode: MULTIRUN
  sweep:
    dir: outputs/sweeps/${sweep.name}
  sweeper:
    params:
      controller: ${sweep.controllers}   # controllers=tuned: the presets and their tuned versions
      disturbance.param_mismatch.bound_m: 0.1,0.3,0.5
      seed: 0,1,2,3,4
