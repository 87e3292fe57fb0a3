# White noise on the measured q and mu (seeded): what makes plain adaptation drift.
measurement_noise:
  kind: measurement_noise
  std_pos: 0.002    # m
  std_theta: 0.002  # rad
  std_v: 0.01       # m/s
  std_w: 0.01       # rad/s
  ranges:
    std_pos: [0.001, 0.005]    # m
    std_theta: [0.001, 0.005]  # rad
    std_v: [0.005, 0.02]       # m/s
    std_w: [0.005, 0.02]       # rad/s
