# Slurm through Dask (pip install 'wmr_exp[dask]'): one Dask worker per Slurm job, each running
# batches of runs. python -m wmr_exp +sweep=disturbance hydra/launcher=dask_slurm \
#   hydra.launcher.cluster.queue=PARTITION hydra.launcher.cluster.account=ACCOUNT hydra.launcher.n_workers=32
# The sweep folder must be on a file system the compute nodes share (run folders, journal).
defaults:
  - dask

n_workers: 16                  # Slurm jobs to start (one single-threaded worker each)
cluster:
  _target_: dask_jobqueue.SLURMCluster
  cores: 1
  processes: 1
  memory: 2GB
  walltime: "01:00:00"
  queue: null                  # the partition
  account: null
  job_extra_directives: []     # more #SBATCH lines, e.g. ["--qos=short"]
