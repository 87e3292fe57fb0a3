# @package _global_
# Issue 24, the dead zone's boundary: paper_deadzone over its width iota x the control period
# dt x the measurement-noise level (scenario.scale times the default noise, std_v = 0.01 m/s),
# on the paper's setup (scenario fixed, q(0) as given), 14 seeds (noise realizations), 60 s.
# The hypothesis: (31)-(33) stop the drift once iota exceeds the noise-driven ||s|| floor.
# iota = 0.5 lies above the floor at every level: xi_hat stays at its transient value, so its
# s1_max_post and s2_max_post measure the floor. 6 x 4 x 3 x 14 = 1008 runs.
defaults:
  - override /disturbance: measurement_noise
sweep:
  name: deadzone
  report: true
sim:
  duration: 60.0
output:
  mcap: false
hydra:
  mode: MULTIRUN
  sweep:
    dir: outputs/sweeps/${sweep.name}
  sweeper:
    params:
      controller: paper_deadzone
      controller.inner.iota: 0.01,0.02,0.05,0.1,0.2,0.5
      sim.dt: 0.002,0.001,0.0005,0.0002
      scenario.scale: 0.5,1,2
      seed: range(14)
