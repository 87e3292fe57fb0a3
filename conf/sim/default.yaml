dt: 0.001             # s, control period (ZOH), one RK4 step of the plant
duration: 20.0        # s
mu_c_dot: exact       # exact (chain rule of (15) through (7)) | backward (difference over dt)
divergence_limit: 10000.0
tol_pos: 0.02         # m, conv_time
tol_theta: 0.02       # rad, conv_time
tol_s: 0.01           # reach_time
