# Every sweep in conf/sweep/, their reports, and one archive (without MCAP files, for size).
# repair_setup runs its own grid (the dt ladder); pipelines/repair.yaml adds its other ladders.
#   python -m wmr_exp.pipeline full
name: full
description: every sweep (paper, ablation, disturbance, stress, offset, timestep, trajectory, uncertainty, factorial, repair, repair_setup, deadzone), their reports, one archive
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
  - sweep: repair
  - sweep: repair_setup
  - sweep: deadzone
  - report: [paper, ablation, disturbance, stress, offset, timestep, trajectory, uncertainty, factorial, repair, repair_setup,
           deadzone]
  - archive: {sweeps: [paper, ablation, disturbance, stress, offset, timestep, trajectory, uncertainty, factorial, repair,
                      repair_setup, deadzone], output: archives/full.zip, mcap: false}
