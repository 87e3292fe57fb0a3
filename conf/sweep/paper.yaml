# @package _global_
# The paper's section-5 setup exactly, without and with a disturbance (Figs. 3-8).
sweep:
  name: paper
  report: true
hydra:
  mode: MULTIRUN
  sweep:
    dir: outputs/sweeps/${sweep.name}
  sweeper:
    params:
      controller: paper
      disturbance: none,sinusoidal
