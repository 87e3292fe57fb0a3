# @package _global_
# Every controller preset on every trajectory (the CSV one uses the shipped waypoints).
defaults:
  - override /hydra/launcher: wmr_exp   # batches on local processes (hydra_plugins/wmr_exp_launcher)
sweep:
  name: trajectory
  report: true
hydra:
  mode: MULTIRUN
  sweep:
    dir: outputs/sweeps/${sweep.name}
  sweeper:
    params:
      controller: paper,paper_deadzone,no_adapt,kanayama_only,classic_smc
      trajectory: circle,figure_eight,line,sinusoid,csv_example
