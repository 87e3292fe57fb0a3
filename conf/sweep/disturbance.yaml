# @package _global_
# Every controller preset under every disturbance kind, on the paper's circle, 3 seeds.
defaults:
  - override /hydra/launcher: wmr_exp   # batches on local processes (hydra_plugins/wmr_exp_launcher)
sweep:
  name: disturbance
  report: true
hydra:
  mode: MULTIRUN
  sweep:
    dir: outputs/sweeps/${sweep.name}
  sweeper:
    params:
      controller: paper,paper_deadzone,no_adapt,kanayama_only,classic_smc
      disturbance: none,constant,sinusoidal,step,random,param_mismatch,payload,friction,measurement_noise,saturation
      seed: 0,1,2
