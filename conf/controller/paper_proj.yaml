# (15) + ASMC (23) with (22) projected onto 0 <= xi_hat_i <= xi_max
# (inner loop asmc_proj: wmr_exp/core/controllers/asmc_proj.py, where its default is justified).
defaults:
  - outer: paper
  - inner: asmc_proj
  - _self_
name: paper_proj
