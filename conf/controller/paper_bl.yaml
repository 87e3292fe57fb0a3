# (15) + ASMC (23) with the boundary layer sat(s / phi_b) for sgn(s), plain (22)
# (inner loop asmc_bl: wmr_exp/core/controllers/asmc_bl.py, where its default is justified).
defaults:
  - outer: paper
  - inner: asmc_bl
  - _self_
name: paper_bl
