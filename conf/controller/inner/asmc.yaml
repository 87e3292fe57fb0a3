# ASMC (18)-(23). eps1, eta1, eta2 are the paper's simulated values; they lie outside
# the ranges 0 < eps_i, eta_i < 1 that its proof assumes (SPEC §1).
kind: asmc
beta1: 5.0
beta2: 1.0
sigma1: 2.0
sigma2: 1.0
eps1: 1.3333333333333333
eps2: 0.5
eta1: 1.5
eta2: 1.1
adaptation: plain   # plain (22) | deadzone (31)-(33) | frozen
iota: 0.01          # dead-zone width on ||s||
xi_init: [0.0, 0.0, 0.0]
