# The paper's exact setup: fixed disturbance values, q(0) as given, no offset.
randomize: false     # true: each seed draws every disturbance part's parameters from its ranges
scale: 1.0           # multiplies every disturbance magnitude (tau_max divided): the stress ladder
ic_pos: 0.0          # m: x(0), y(0) offsets drawn per seed, uniform in [-ic_pos, ic_pos]
ic_heading: 0.0      # rad: theta(0) offset drawn per seed, uniform in [-ic_heading, ic_heading]
offset_x: 0.0        # m: frame offset, the reference and q(0) moved by (offset_x, offset_y)
offset_y: 0.0        # m
tau_authority: 2.0   # N m per wheel: the torque budget disturbances are sized against (dist_frac)
