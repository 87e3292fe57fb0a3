# @package _global_
# Levels of parameter mismatch (true m and I within +-bound, r within +-5 %), 5 seeds.
defaults:
  - override /hydra/launcher: joblib
sweep:
  name: uncertainty
  report: true
disturbance:
  param_mismatch:
    kind: param_mismatch
hydra:
  mode: MULTIRUN
  sweep:
    dir: outputs/sweeps/${sweep.name}
  sweeper:
    params:
      controller: paper,paper_deadzone,no_adapt,kanayama_only,classic_smc
      disturbance: param_mismatch
      +level: 0.1,0.3,0.5
      seed: 0,1,2,3,4
