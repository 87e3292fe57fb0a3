# (15) + ASMC (23) with the sigma-modification of (22), xi_hat' = ||s|| phi - sigma_a xi_hat
# (inner loop asmc_sigma: wmr_exp/core/controllers/asmc_sigma.py, where its default is justified).
defaults:
  - outer: paper
  - inner: asmc_sigma
  - _self_
name: paper_sigma
