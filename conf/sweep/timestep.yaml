# @package _global_
# Sensitivity to the control period: dt = 2, 1, 0.5, 0.2 ms on the paper's setup over 60 s
# (when plain adaptation diverges, and how much the sign terms chatter, against dt).
defaults:
sweep:
  name: timestep
  report: true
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
      controller: paper,paper_deadzone,no_adapt,classic_smc
      sim.dt: 0.002,0.001,0.0005,0.0002
