# @package _global_
# The paper's pendulum study (Fig. 2, 4-10, 20, 21 and summary.json) in the run dir:
#   landscape-gym experiment=pendulum_study
defaults:
  - override /env: pendulum
run: pendulum_study
hydra:
  run:
    dir: outputs/pendulum_study/${now:%Y-%m-%d_%H-%M-%S}
