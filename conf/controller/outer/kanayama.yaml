# Kanayama et al. 1991 (paper ref. [14]); critically damped about the circle (SPEC §4).
kind: kanayama
k_x: 1.0      # 1/s
k_y: 1.0      # 1/m^2
k_theta: 2.0  # 1/m
