# True m, I, r scaled by factors drawn per seed in [1 - bound, 1 + bound] (null = drawn);
# with scenario.randomize the factors are drawn from ranges instead.
param_mismatch:
  kind: param_mismatch
  bound_m: 0.2
  bound_I: 0.2
  bound_r: 0.05
  m_scale: null
  I_scale: null
  r_scale: null
  ranges:
    m_scale: [0.5, 2.0]   # true mass 2-8 kg
    I_scale: [0.5, 2.0]   # true inertia 1.25-5 kg m^2
    r_scale: [0.9, 1.1]   # true wheel radius +-10 %
