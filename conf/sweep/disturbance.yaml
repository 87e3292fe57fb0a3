# @package _global_
# Every controller preset under every disturbance kind, on the paper's circle, 3 seeds.
defaults:
  - override /hydra/launcher: joblib
sweep:
  name: disturbance
  report: true
hydra:
  mode: MULTIRUN
  sweep:
    dir: outputs/sweeps/${sweep.name}
  sweeper:
    params:
      controller: ${sweep.controllers}   # controllers=tuned: the presets and their tuned versions
      disturbance: none,constant,sinusoidal,step,random,param_mismatch,payload,friction,measurement_noise,saturation
      seed: 0,1,2
