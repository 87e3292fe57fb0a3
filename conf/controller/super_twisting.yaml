# (15) + super-twisting sliding mode (second-order SMC, Levant 1993; Moreno & Osorio 2012) on the
# linear surface of classic_smc: a continuous torque (wmr_exp/core/controllers/super_twisting.py).
defaults:
  - outer: paper
  - inner: super_twisting
  - _self_
name: super_twisting
