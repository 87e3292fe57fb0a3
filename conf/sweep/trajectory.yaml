# @package _global_
# Every controller preset on every trajectory (the CSV one uses the shipped waypoints).
sweep:
  name: trajectory
  report: true
hydra:
  mode: MULTIRUN
  sweep:
    dir: outputs/sweeps/${sweep.name}
  sweeper:
    params:
      controller: ${sweep.controllers}   # controllers=tuned: the presets and their tuned versions
      trajectory: circle,figure_eight,line,sinusoid,csv_example
