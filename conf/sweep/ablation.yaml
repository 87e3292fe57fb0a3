# @package _global_
# Plain vs dead-zone vs frozen adaptation under measurement noise, long enough to show drift.
sweep:
  name: ablation
  report: true
sim:
  duration: 60.0
hydra:
  mode: MULTIRUN
  sweep:
    dir: outputs/sweeps/${sweep.name}
  sweeper:
    params:
      controller: paper,paper_deadzone,no_adapt
      disturbance: measurement_noise
      seed: 0,1,2
