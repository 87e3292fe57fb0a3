step:
  kind: step
  t0: 5.0  # s
  F: 2.0   # N
  T: 1.0   # N m
