# tau_d_bar = (A sin(w t + phase), A cos(w t + phase))
sinusoidal:
  kind: sinusoidal
  A: 1.0       # N and N m
  w: 1.0       # rad/s
  phase: 0.0   # rad
  ranges:
    A: [2.0, 8.0]                    # N, N m: up to 10 % (force) and 40 % (torque) of the authority
    w: [0.5, 12.0]                   # rad/s: 0.08-1.9 Hz
    phase: [0.0, 6.283185307179586]  # rad
