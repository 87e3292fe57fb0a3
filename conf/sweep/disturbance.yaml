# @package _global_
# Every controller preset under every disturbance kind, on the paper's circle, 3 seeds.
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
