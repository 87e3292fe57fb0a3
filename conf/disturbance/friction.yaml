friction:
  kind: friction
  viscous: 0.5     # N s/m
  coulomb: 0.2     # N
  viscous_w: 0.1   # N m s
  coulomb_w: 0.05  # N m
  ranges:
    viscous: [1.0, 4.0]     # N s/m: 2-8 N at v_r = 2 m/s
    coulomb: [0.5, 2.0]     # N
    viscous_w: [0.2, 1.0]   # N m s: at omega_r = 1 rad/s
    coulomb_w: [0.1, 0.5]   # N m
