# tau_d_bar = (A sin(w t), A cos(w t))
sinusoidal:
  kind: sinusoidal
  A: 1.0   # N and N m
  w: 1.0   # rad/s
