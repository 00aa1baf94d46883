# The paper's inverted pendulum (§3): one torque, 0.1 s steps, no termination of its own.
defaults:
  - base_env
  - _self_
name: pendulum
id: landscape_gym/InvertedPendulum-v0
control_hz: null
step_seconds: 0.1
kwargs:
  initial_angle: 0.5
