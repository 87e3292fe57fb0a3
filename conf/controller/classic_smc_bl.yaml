# (15) + classic SMC with a boundary layer: K sat(s / phi) instead of K sgn(s) (Slotine & Li
# 1991, section 7.3): no chattering; |s| ends within phi (wmr_exp/core/controllers/classic_smc.py).
defaults:
  - outer: paper
  - inner: smc
  - _self_
name: classic_smc_bl
inner:
  phi: 0.05   # m/s (rad/s); the layer's slope K / phi = 40 1/s
