# The primary config of `landscape-gym`. Every group option extends a schema of landscape_gym/cli/config.py,
# so a misspelt key, a wrong type or a misspelt choice fails before anything is trained. Override anything:
#   landscape-gym algo=sac env=hopper horizon_s=5
#   landscape-gym -m algo=ppo,sac,cmaes horizon_s=1,5,10,20 seed=0,1,2 hydra/launcher=joblib
defaults:
  - base_config
  - env: hopper
  - algo: ppo
  - wrappers: [determinism]
  - landscape: default
  - _self_
  # last, so that an experiment's values (its hydra.sweep.dir too) win over the ones above
  - experiment: null

# Run folders are named algo_env_horizon_seed first (ppo_hopper_h5.0_s0_...): TensorBoard names a run by its path
# under --logdir and its run list shows the first 30 or so characters, so the part that tells runs apart comes first.
hydra:
  run:
    dir: outputs/runs/${algo.name}_${env.name}_${horizon_tag:${horizon_s},${horizon_steps},${env.id}}_s${seed}_${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: outputs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    # the job number last: it keeps two jobs that differ in a setting not named here apart
    subdir: ${algo.name}_${env.name}_${horizon_tag:${horizon_s},${horizon_steps},${env.id}}_s${seed}_${hydra.job.num}
  job:
    chdir: false
    name: app  # the job's log is <run dir>/app.log (Hydra names it after the job)
  # At the end of a sweep: summary.csv in the sweep folder, and the table printed (landscape_gym/cli/summary.py).
  callbacks:
    sweep_summary:
      _target_: landscape_gym.cli.summary.SweepSummary
  # The job's lines go to the console as they are and, time-stamped, to <run dir>/app.log. Which rollout engine
  # each objective runs on (one line per objective: the callback's, the final slice's) goes to app.log only.
  job_logging:
    formatters:
      plain:
        format: '%(message)s'
    handlers:
      console:
        formatter: plain
    loggers:
      landscape_gym.engines.selection:
        level: INFO
        handlers: [file]
        propagate: false
  help:
    app_name: landscape-gym
    header: |
      landscape-gym: train PPO, A2C, SAC, TD3, DDPG (Stable-Baselines3) or CMA-ES on any Gymnasium env and log
      random 2D slices of the optimization landscape to TensorBoard as it trains (docs/cli.md).
      Rerun a command with the same hydra.run.dir to resume it (resume=false starts over).
    footer: |
      Print the composed config: landscape-gym --cfg job. Slice a saved checkpoint: landscape-gym-slice --help.
      Powered by Hydra (https://hydra.cc); --hydra-help for Hydra's own options.
