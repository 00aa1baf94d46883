# @package _global_
# The paper's scale of §9.4 (Fig. 18: 4 tasks x 3 methods x 4 horizons x 10 seeds; Fig. 22-25: 100 x 100
# grids of the mean of 10 episodes, blurred with sigma 1). Days of CPU: run it on a cluster
# (hydra/launcher=slurm or ray_cluster, docs/cli.md).
#   landscape-gym -m experiment=mujoco_study_full
defaults:
  - mujoco_study
  - override /hydra/launcher: joblib

total_timesteps: 5000000
budgets: {}
landscape:
  resolution: 21
  slices: 10
  final_resolution: 101
  final_episodes: 10
  blur: 1.0

hydra:
  launcher:
    n_jobs: -1
  sweep:
    dir: outputs/mujoco_study_full/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      env: hopper,walker2d,halfcheetah,humanoid
      horizon_s: 1,5,10,20
      algo: cmaes,ppo,sac
      seed: range(10)
