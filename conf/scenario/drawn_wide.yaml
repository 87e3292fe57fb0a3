# As drawn, with initial conditions that include |theta_e(0)| > pi/2 (and beyond pi, where
# the half-angle law (15) jumps): q(0) offset by up to 1 m and 3 rad.
defaults:
  - fixed
  - _self_
randomize: true
ic_pos: 1.0
ic_heading: 3.0
