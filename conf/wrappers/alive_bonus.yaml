# AliveBonus: +bonus on every non-terminal step, -termination_penalty on the terminal step (§7).
alive_bonus:
  enabled: true
