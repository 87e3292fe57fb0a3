# Classic SMC: s = mu_e + lam int mu_e dt, tau = G^-1 (mu_c' + lam mu_e + k sgn(s)).
kind: smc
lam: 5.0   # 1/s
k: 2.0     # m/s^2 (rad/s^2)
phi: 0.0   # boundary layer width; 0 = pure sign
