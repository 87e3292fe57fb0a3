# @package _global_
# The frame-offset axis (SPEC §5): the same task moved in the world frame (the reference's
# start and q(0) shifted by the same vector). Translation-invariant controllers give the same
# errors at every offset; the paper's d_hat uses ||q|| and does not. Circle and line, 20 s.
defaults:
sweep:
  name: offset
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
      trajectory: circle,line
      scenario.offset_x: 0,1,3,10,30,100
