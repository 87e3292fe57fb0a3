step:
  kind: step
  t0: 5.0  # s
  F: 2.0   # N
  T: 1.0   # N m
  ranges:
    t0: [10.0, 40.0]  # s: after the transient, inside a 60 s horizon
    F: [4.0, 16.0]    # N: 5-20 % of the authority (80 N)
    T: [1.0, 4.0]     # N m: 5-20 % of the authority (20 N m)
