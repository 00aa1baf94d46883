# Two jobs at a time on this machine (the joblib launcher, one process per job, one thread each):
#   landscape-gym -m hydra/launcher=local2 algo=ppo,cmaes
defaults:
  - joblib
n_jobs: 2
