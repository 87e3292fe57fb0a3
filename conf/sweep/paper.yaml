# @package _global_
# The paper's section-5 setup exactly, without and with a disturbance (Figs. 3-8), for the
# paper's controller (15)+(23) with its adaptation (22) and with the dead-zone one of Remark 2.
sweep:
  name: paper
  report: true
hydra:
  mode: MULTIRUN
  sweep:
    dir: outputs/sweeps/${sweep.name}
  sweeper:
    params:
      controller: paper,paper_deadzone
      disturbance: none,sinusoidal
