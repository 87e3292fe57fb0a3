saturation:
  kind: saturation
  tau_max: 2.0  # N m per wheel (also the default torque authority, scenario.tau_authority)
  ranges:
    tau_max: [1.5, 4.0]  # N m
