# A payload added at t0. On the constant-speed circle mu' ~ 0 after the transient, so a
# mass change alone barely acts there; it matters where the reference accelerates.
payload:
  kind: payload
  t0: 10.0  # s
  dm: 2.0   # kg
  dI: 0.5   # kg m^2
  ranges:
    t0: [10.0, 40.0]  # s
    dm: [2.0, 8.0]    # kg: 50-200 % of m
    dI: [0.5, 2.5]    # kg m^2: 20-100 % of I
