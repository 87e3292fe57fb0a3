# Issue 24: the repairs of the paper's law against paper, paper_deadzone and no_adapt.
#   python -m wmr_exp.pipeline repair        (a second run reuses every step)
# Two folders, one report each:
# - repair: the main job's drawn scenarios x 14 seeds x 60 s (conf/sweep/repair.yaml, 784 runs);
# - repair_setup: the paper's setup, without and with the default noise: the time-step ladder
#   (the sweep file's own grid, 64 runs), then, into the same folder, grids of other shapes that
#   Hydra's one cartesian product a sweep cannot join to it: the frame-offset ladder at dt = 1 ms
#   (80 runs; offset 0 is the dt = 1 ms row) and each repair's main parameter in 1-2-5 steps over
#   the range its docstring discusses (96 runs; paper_qe's ladder is the frame offset, it has no
#   parameter of its own). 240 runs.
name: repair
description: "issue 24: the five repairs, paper, paper_deadzone, no_adapt: main job's scenarios; dt, frame-offset and parameter ladders on the paper's setup; two reports"
steps:
  - sweep: repair
  - sweep: repair_setup
    grids:
      - []
      - [sim.dt=0.001, "scenario.offset_x=1,3,10,30,100"]
      - [controller=paper_sigma, sim.dt=0.001, "controller.inner.sigma_a=0.01,0.02,0.05,0.1,0.2,0.5,1,2,5,10"]
      - [controller=paper_emod, sim.dt=0.001, "controller.inner.sigma_e=0.1,0.2,0.5,1,2,5,10,20,50,100,200,500,1000"]
      - [controller=paper_proj, sim.dt=0.001, "controller.inner.xi_max=0.01,0.02,0.05,0.1,0.2,0.5,1,2,5,10,20,50,100"]
      - [controller=paper_bl, sim.dt=0.001, "controller.inner.phi_b=0.001,0.002,0.005,0.01,0.02,0.05,0.1,0.2,0.5,1,2,5"]
  - report: [repair, repair_setup]
