# @package _global_
# The tuning protocol's training scenarios (conf/tune/protocol.yaml, tune.train.scenarios) on
# held-out seeds 0-9: the tuned presets on new draws of the distribution they were tuned on.
# Use with controllers=tuned (each preset beside its tuned version).
defaults:
sweep:
  name: heldout
  report: true
hydra:
  mode: MULTIRUN
  sweep:
    dir: outputs/sweeps/${sweep.name}
  sweeper:
    params:
      controller: ${sweep.controllers}
      disturbance: "[param_mismatch,random],[param_mismatch,step],[param_mismatch,sinusoidal],[param_mismatch,measurement_noise]"
      seed: range(0,10)
