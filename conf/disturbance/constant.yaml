# A constant force and torque from t_start on. ranges: drawn per seed with scenario.randomize.
constant:
  kind: constant
  F: 1.0        # N
  T: 0.5        # N m
  t_start: 0.0  # s (> 0: an onset)
  ranges:
    F: [2.0, 8.0]   # N: 2.5-10 % of the authority 2 tau_a / r = 80 N
    T: [0.5, 2.0]   # N m: 2.5-10 % of 2 b tau_a / r = 20 N m
