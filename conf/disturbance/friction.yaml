friction:
  kind: friction
  viscous: 0.5     # N s/m
  coulomb: 0.2     # N
  viscous_w: 0.1   # N m s
  coulomb_w: 0.05  # N m
