# Plain velocity loop: tau = G^-1 (mu_c' + k_p mu_e).
kind: velocity
k_p: 10.0  # 1/s
