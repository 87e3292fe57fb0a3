constant:
  kind: constant
  F: 1.0        # N
  T: 0.5        # N m
  t_start: 0.0  # s
