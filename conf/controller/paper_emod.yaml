# (15) + ASMC (23) with the e-modification of (22), xi_hat' = ||s|| (phi - sigma_e xi_hat)
# (inner loop asmc_emod: wmr_exp/core/controllers/asmc_emod.py, where its default is justified).
defaults:
  - outer: paper
  - inner: asmc_emod
  - _self_
name: paper_emod
