# Band-limited Gaussian force/torque (seeded).
random:
  kind: random
  std_F: 0.5       # N
  std_T: 0.25      # N m
  cutoff_hz: 5.0
  order: 4
