# Band-limited Gaussian force/torque (seeded).
random:
  kind: random
  std_F: 0.5       # N
  std_T: 0.25      # N m
  cutoff_hz: 5.0
  order: 4
  ranges:
    std_F: [2.0, 8.0]      # N
    std_T: [0.5, 2.0]      # N m
    cutoff_hz: [1.0, 10.0] # Hz
