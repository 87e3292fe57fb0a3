# True m, I, r scaled by factors drawn per seed in [1 - bound, 1 + bound] (null = drawn).
param_mismatch:
  kind: param_mismatch
  bound_m: 0.2
  bound_I: 0.2
  bound_r: 0.05
  m_scale: null
  I_scale: null
  r_scale: null
