# (15) + ASMC (23) with d_hat on the tracking error, xi0 + xi1 ||q_e|| + xi2 ||q'||^2, plain (22):
# translation invariant (inner loop asmc_qe: wmr_exp/core/controllers/asmc_qe.py).
defaults:
  - outer: paper
  - inner: asmc_qe
  - _self_
name: paper_qe
