# Slurm through Hydra's submitit plugin: python -m wmr_exp +sweep=disturbance hydra/launcher=slurm
# Set partition/account for your cluster (hydra.launcher.partition=..., hydra.launcher.account=...).
defaults:
  - submitit_slurm

timeout_min: 30
cpus_per_task: 1
mem_gb: 2
tasks_per_node: 1
nodes: 1
array_parallelism: 256
partition: null
