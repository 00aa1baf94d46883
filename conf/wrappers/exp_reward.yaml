# ExponentiatedReward: sum_i w_i exp(-c_i) over the env's named cost terms (eq 4).
exp_reward:
  enabled: true
