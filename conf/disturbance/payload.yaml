payload:
  kind: payload
  t0: 10.0  # s
  dm: 2.0   # kg
  dI: 0.5   # kg m^2
