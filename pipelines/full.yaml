# Every sweep in conf/sweep/, their reports, and one archive (without MCAP files, for size).
#   python -m wmr_exp.pipeline full
name: full
description: every sweep (paper, ablation, disturbance, trajectory, uncertainty), their reports, one archive
steps:
  - sweep: paper
  - sweep: ablation
  - sweep: disturbance
  - sweep: trajectory
  - sweep: uncertainty
  - report: [paper, ablation, disturbance, trajectory, uncertainty]
  - archive: {sweeps: [paper, ablation, disturbance, trajectory, uncertainty], output: archives/full.zip, mcap: false}
