# @package _global_
# Each disturbance kind, and combinations, scaled over a geometric ladder (scenario.scale:
# every magnitude times s, the torque limit divided by s) from 1/4 to 64 times its fixed
# default, until each controller breaks; the paper's 20 s on the circle, one fixed instance
# per rung (deterministic: one seed).
defaults:
sweep:
  name: stress
  report: true
output:
  mcap: false
hydra:
  mode: MULTIRUN
  sweep:
    dir: outputs/sweeps/${sweep.name}
  sweeper:
    params:
      controller: ${sweep.controllers}   # controllers=tuned: the presets and their tuned versions
      disturbance: constant,sinusoidal,step,random,param_mismatch,payload,friction,measurement_noise,saturation,[step,random,param_mismatch],[sinusoidal,friction,measurement_noise]
      scenario.scale: 0.25,0.5,1,2,4,8,16,32,64
