# Every sweep in conf/sweep/, their reports, and one archive (without MCAP files, for size).
#   python -m wmr_exp.pipeline full
name: full
description: every sweep (paper, ablation, disturbance, stress, offset, timestep, trajectory, uncertainty, factorial), their reports, one archive
steps:
  - sweep: paper
  - sweep: ablation
  - sweep: disturbance
  - sweep: stress
  - sweep: offset
  - sweep: timestep
  - sweep: trajectory
  - sweep: uncertainty
  - sweep: factorial
  - report: [paper, ablation, disturbance, stress, offset, timestep, trajectory, uncertainty, factorial]
  - archive: {sweeps: [paper, ablation, disturbance, stress, offset, timestep, trajectory, uncertainty, factorial], output: archives/full.zip, mcap: false}
