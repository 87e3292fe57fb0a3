# (15) + ASMC (23) with xi_hat frozen at its initial values.
defaults:
  - outer: paper
  - inner: asmc
  - _self_
name: no_adapt
inner:
  adaptation: frozen
