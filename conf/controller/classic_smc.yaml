# (15) + classic SMC: linear surface, constant-gain reaching law.
defaults:
  - outer: paper
  - inner: smc
  - _self_
name: classic_smc
