# @package _global_
# Plain vs dead-zone vs frozen adaptation under measurement noise, long enough to show drift,
# over the dead-zone width iota (controller.inner.iota; only paper_deadzone uses it: the other
# two are the same runs on every iota and stand as references). Drawn noise levels and q(0);
# 12 seeds: 2^-11 x 40 tests = 0.02 < 0.05 after Holm's correction (10 seeds could not).
defaults:
  - override /scenario: drawn
sweep:
  name: ablation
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
      controller: paper,paper_deadzone,no_adapt
      disturbance: measurement_noise
      controller.inner.iota: 0.005,0.01,0.02,0.05,0.1
      seed: range(12)
