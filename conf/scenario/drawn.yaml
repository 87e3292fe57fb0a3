# Every seed draws a scenario instance: the disturbance parts' parameters from their ranges,
# and q(0) offset by up to 0.5 m in x and y and 0.5 rad in heading (|theta_e(0)| <= 1.03 rad).
defaults:
  - fixed
  - _self_
randomize: true
ic_pos: 0.5
ic_heading: 0.5
