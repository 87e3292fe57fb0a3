saturation:
  kind: saturation
  tau_max: 2.0  # N m per wheel
