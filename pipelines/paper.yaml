# The paper study end to end: the paper's section-5 setup (Figs. 3-8), the dead-zone/frozen
# adaptation ablation and the disturbance sweep, their reports, and one archive.
#   python -m wmr_exp.pipeline paper        (a second run reuses every step)
name: paper
description: paper preset (Figs. 3-8), ablation and disturbance sweeps, their reports, one archive
steps:
  - sweep: paper            # python -m wmr_exp +sweep=paper hydra.sweep.dir=outputs/sweeps/paper
    overrides: []
  - sweep: ablation
  - sweep: disturbance
  - report: [paper, ablation, disturbance]
  - archive: {sweeps: [paper, ablation, disturbance], output: archives/paper.zip, mcap: false}
