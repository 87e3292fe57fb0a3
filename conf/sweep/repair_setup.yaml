# @package _global_
# Issue 24 on the paper's setup (scenario fixed, q(0) as given, 60 s), without and with the
# default measurement noise (seed 0: one noise realization; the setup is otherwise
# deterministic): the repairs, paper, paper_deadzone and no_adapt over the time-step ladder
# dt = 2, 1, 0.5, 0.2 ms at frame offset 0 (8 x 4 x 2 = 64 runs). pipelines/repair.yaml adds
# to this folder the frame-offset ladder (1-100 m at dt = 1 ms) and each repair's parameter
# ladder, grids of other shapes (its `grids:`), so that one metrics.parquet holds them all; a
# row's ladder is the column it sets (sim.dt, scenario.offset_x or controller.inner.<param>).
sweep:
  name: repair_setup
  report: true
  presets: paper,paper_deadzone,paper_sigma,paper_emod,paper_proj,paper_qe,paper_bl,no_adapt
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
      controller: ${sweep.controllers}
      sim.dt: 0.002,0.001,0.0005,0.0002
      scenario.offset_x: 0
      disturbance: none,measurement_noise
