# The paper's dual loop: kinematic loop (15) + ASMC (23) with plain adaptation (22).
defaults:
  - outer: paper
  - inner: asmc
  - _self_
name: paper
