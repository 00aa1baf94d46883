# A running Ray cluster (pip install hydra-ray-launcher); see docs/cli.md.
#   ray start --head   # or connect to an existing cluster: hydra.launcher.ray.init.address=auto
#   landscape-gym -m hydra/launcher=ray_cluster algo=ppo,sac,cmaes seed=0,1,2
defaults:
  - ray
ray:
  init:
    address: auto
  remote:
    num_cpus: 1
