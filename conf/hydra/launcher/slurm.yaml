# Slurm through submitit (pip install hydra-submitit-launcher); see docs/cli.md.
#   landscape-gym -m hydra/launcher=slurm hydra.launcher.partition=cpu algo=ppo,sac,cmaes seed=0,1,2
defaults:
  - submitit_slurm
cpus_per_task: 1
tasks_per_node: 1
mem_gb: 4
timeout_min: 240
